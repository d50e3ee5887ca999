# The wind grid of `borea campaign --preset wind` (issue 17 item 8; docs/campaign.md "Wind grid"):
# the paper mission at every mean wind x heading x noise seed below, with config/environment.yaml's
# light turbulence and 2 m/s gust left on and the nominal plant otherwise (no other dispersion), so a
# cell differs from its neighbours only by the wind. Run i flies grid point i (the last name fastest).
grid:
  # mean wind, m/s: calm to 15 m/s (issue 17: "winds to 15 m/s"); 10 m/s is the rtk target of issue 17
  wind_speed_m_s: [0.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 15.0]
  # 8 headings (meteorological "from", clockwise from north): the mission flies east, so 270 = tail wind
  wind_from_deg: [0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0]
  # sensor noise, bias and turbulence realisations (the scenario's own seed is 1)
  noise_seed: [1, 2, 3]

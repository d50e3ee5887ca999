"""The odometry covariance of a configuration's navigation (nav_msgs/Odometry), computed once per node.

It combines the predictor error covariances of :mod:`borea_sim.design.covariance` (eqs. C1–C13,
``docs/gnc.md`` section 9) with the gains navigation flies (:mod:`borea_sim.design.bandwidth`, rule B2),
so it lives above both (a module of its own: ``bandwidth`` imports ``covariance``).
"""

from __future__ import annotations

import math

import numpy as np

from borea_sim.design.bandwidth import aided_gains, design_for_fix
from borea_sim.design.covariance import (
    OdometryCovariance,
    attitude_error_covariance,
    position_error_covariance,
)
from borea_sim.maths.pole_placement import attitude_predictor_gains

__all__ = ["predictor_covariance"]


def predictor_covariance(cfg) -> OdometryCovariance:
    """The odometry covariance of the navigation of ``cfg`` (a :class:`borea_sim.sim_config.SimConfig`)."""
    from borea_sim.plant.wind import turbulence_sigma_tau

    nav, T = cfg.gnc.navigation, cfg.gnc.timing.control_dt_s
    n = round(nav.position_measurement_period_s / T)
    gps = cfg.sensors.gps
    latency = min(n, math.ceil(gps.latency_s / T - 1e-9))  # control steps from validity to use
    gm = gps.correlated_std_enu_m
    white = gps.white_std_enu_m
    env = cfg.environment
    k_drag = cfg.gnc.guidance.wind_envelope.drag_rate_per_s
    if env.wind.enabled and env.wind.turbulence.enabled:
        sigma_w, tau_w = turbulence_sigma_tau(env.wind.turbulence)
    else:
        sigma_w, tau_w = np.zeros(3), np.ones(3)
    # (C1): in the rotor plane a = k v_turb (rotor drag); along the thrust axis only the parasitic drag
    # a = ρ C_dA |w| w / (2 m), whose std for a zero-mean Gaussian w is ρ C_dA √3 σ_w² / (2 m)
    sigma_w = np.asarray(sigma_w, dtype=float)
    veh = cfg.vehicle
    accel_std = np.array([k_drag * sigma_w[0], k_drag * sigma_w[1],
                          env.air_density_kg_m3 * veh.parasitic_drag_area_m2[2] * math.sqrt(3.0)
                          * sigma_w[2] ** 2 / (2.0 * veh.mass_kg)])
    # the gains navigation flies: rule (B2) at the accuracy the receiver reports (docs/gnc.md §3.5), and the
    # velocity-aided ones where the receiver's Doppler velocity estimates the velocity better (§3.6)
    bound = nav.max_velocity_error_std_m_s
    flown = []
    for eig, fix_std, dop_std, vert in (
            (nav.horizontal_eigenvalues, gps.horizontal_std_m, gps.velocity_std_m_s[0], False),
            (nav.vertical_eigenvalues, gps.vertical_std_m, gps.velocity_std_m_s[1], True)):
        d = design_for_fix(tuple(eig), n, T, fix_std, bound)
        flown.append(aided_gains(d, d.gains, tuple(nav.velocity_aided_eigenvalues), n, T, fix_std, dop_std,
                                 nav.velocity_aided_min_position_rad_s,
                                 vert and not nav.velocity_aided_vertical_at_full_bandwidth)[0])
    gh, gz = flown
    gains = (gh, gh, gz)
    vel_std = (gps.velocity_std_m_s[0], gps.velocity_std_m_s[0], gps.velocity_std_m_s[1])
    ahrs = nav.ahrs
    # (C10) the tilt error from the predictors' disturbance error is the hover-gated fallback's; the receiver
    # gives Doppler velocity, so the filter's gravity reference is the GNSS velocity change (docs/gnc.md §3
    # item 6), whose white noise σ_v leaves a tilt error of σ ≈ k_a σ_v / g (V2)
    aided = gps.velocity_accuracy_m_s > 0.0
    pos = [position_error_covariance(gains[i], n, T, white_std_m=float(white[i]), gm_std_m=float(gm[i]),
                                     gm_tau_s=gps.correlation_time_s, accel_std_m_s2=float(accel_std[i]),
                                     accel_tau_s=float(tau_w[i]),
                                     tilt_gain_rad_s=ahrs.accel_gain_rad_s if i < 2 and not aided else 0.0,
                                     gravity_m_s2=env.gravity_m_s2, latency_steps=latency,
                                     velocity_std_m_s=float(vel_std[i]) if gains[i].kv > 0.0 else 0.0)
           for i in range(3)]
    imu = cfg.sensors.imu
    n_g = imu.gyro.noise_density
    rate_std = n_g / math.sqrt(T)  # the mean of the IMU samples of one step (C8)
    # (C9) complementary filter: angle error of gyro white noise under a first-order correction k
    tilt_std = n_g / math.sqrt(2.0 * ahrs.accel_gain_rad_s)
    yaw_std = n_g / math.sqrt(2.0 * ahrs.mag_gain_rad_s)
    att = attitude_error_covariance(attitude_predictor_gains(nav.attitude_eigenvalues), T,
                                    angle_std=tilt_std, rate_std_rad_s=rate_std)
    spin = attitude_error_covariance(attitude_predictor_gains(nav.spin_eigenvalues), T,
                                     angle_std=yaw_std, rate_std_rad_s=rate_std)
    # (C11) the heading reference's residual hard iron: a constant per flight, passed at DC gain 1
    site = cfg.site
    b_h = site.magnetic_intensity_T * math.cos(math.radians(site.magnetic_inclination_deg))
    yaw_bias_var = (cfg.sensors.magnetometer.hard_iron_std_T / b_h) ** 2
    pose = np.zeros((6, 6))
    twist = np.zeros((6, 6))
    for i in range(3):
        pose[i, i], twist[i, i] = pos[i][0, 0], pos[i][1, 1]
    # (C12) an accelerometer offset b tilts the gravity reference by b/g (unobservable in hover)
    tilt_bias_var = (imu.accel.turn_on_bias_std / env.gravity_m_s2) ** 2
    if aided:
        tilt_bias_var += (ahrs.accel_gain_rad_s * gps.velocity_std_m_s[0] / env.gravity_m_s2) ** 2  # (V2)
    # roll (about L x) follows the north axis' tilt reference, pitch the east axis' (C10)
    roll_var = att[0, 0] + pos[1][2, 2] + tilt_bias_var
    pitch_var = att[0, 0] + pos[0][2, 2] + tilt_bias_var
    # (C13) a tilt error δ turns the measured field's horizontal part by δ tan(I) (I: inclination)
    tan_i = math.tan(math.radians(site.magnetic_inclination_deg))
    yaw_var = spin[0, 0] + yaw_bias_var + tan_i ** 2 * 0.5 * (roll_var + pitch_var - 2.0 * att[0, 0])
    for i, var, c in ((3, roll_var, att), (4, pitch_var, att), (5, yaw_var, spin)):
        pose[i, i], twist[i, i] = var, c[1, 1]
    return OdometryCovariance(pose, twist)

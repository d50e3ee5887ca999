"""`borea bench`: every real-time factor is also a multiple of the machine reference (issue 9 section 8)."""

from borea_tools.bench.run import _table, add_rk4_multiples


def test_rtf_figures_get_multiples_of_the_rk4_reference():
    res = {"machine": {"bare_rk4_rtf": 20.0},
           "batch": {"ideal": {"real_time_factor": 100.0}, "datasheet": {"real_time_factor": 80.0}},
           "graph": {"real_time_factor": 10.0, "cpu_s_per_sim_s_total": 0.25},
           "ros": {"lockstep_rtf_embedded": 30.0, "lockstep_rtf_rclpy": 5.0}}
    add_rk4_multiples(res, 20.0)
    assert res["batch"]["ideal"]["real_time_factor_x_rk4"] == 5.0
    assert res["batch"]["datasheet"]["real_time_factor_x_rk4"] == 4.0
    assert res["graph"]["real_time_factor_x_rk4"] == 0.5
    assert res["graph"]["sim_s_per_cpu_s_x_rk4"] == 0.2  # 4 sim s per CPU s against 20
    assert res["ros"]["lockstep_rtf_embedded_x_rk4"] == 1.5 and "lockstep_rtf_mixed_x_rk4" not in res["ros"]


def test_unavailable_groups_are_left_alone_and_the_table_names_the_reference():
    res = {"machine": {"bare_rk4_rtf": 20.0}, "graph": {"unavailable": "no DDS"}}
    add_rk4_multiples(res, 20.0)
    assert res["graph"] == {"unavailable": "no DDS"}
    assert "bare Python RK4" in _table(res).splitlines()[0]

# Real-time graphs (`borea run sim --realtime`, `borea run hw`): scheduling of the node processes and the
# control-deadline monitor of every node (borea_ros/realtime.py). Lockstep runs are not affected (they use
# SCHED_BATCH and pinning, borea_ros/runner.py).

scheduling:
  rt_policy: rr              # rr | fifo | none. As root (or with CAP_SYS_NICE) the nodes run real-time:
                             # SCHED_RR shares the CPU round-robin among equal-priority nodes (FIFO would
                             # let one node hold it). The kernel's RT throttling (95 % per second by
                             # default) keeps the machine usable if a node spins
  rt_priority: 10            # low RT priority (1..99): above every normal process (busy loops, compilers),
                             # below kernel threads (50) and audio/IRQ threads
  io_rt_priority: 20         # the node on the hardware link (mavlink_bridge: ~5 % of a core) above the compute
                             # nodes: an equal-priority RR node busy for its whole 100 ms quantum
                             # (sched_rr_timeslice_ms; start-up imports, JIT) delayed the link's input by
                             # ~100 ms, read as a silent vehicle (docs/mavlink.md section 12)
  vehicle_rt_priority: 30    # `borea vehicle-emulator` / the test's emulator thread beside the graph: it stands
                             # for the board's own computer, which the GNC's load never delays
  nice: -10                  # fallback without RT privileges (needs RLIMIT_NICE / CAP_SYS_NICE): a 10-level
                             # better nice is ~9x the CPU weight of a nice-0 busy loop (CFS: 1.25^10)

deadline:
  late_factor: 1.0           # a tick's output later than 1 control period (20 ms, Table 2) beyond the
                             # node's best-case latency is a deadline miss
  window_s: 2.0              # the level is judged over the last 2 s (100 control ticks)
  warn_misses: 1             # >= 1 miss in the window: WARN
  error_fraction: 0.2        # >= 20 % of the window's ticks missed (or no tick for 5 periods): ERROR,
                             # control is starved (the simulated board falls back after its own timeout)

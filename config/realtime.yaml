# Realtime runs (scripts/run_experiment.sh --realtime, benchmarks/bench_realtime.py): the driver
# and the controller processes scheduled SCHED_FIFO, as ros2_control's controller_manager runs
# its update thread (its thread_priority parameter, default 50), with memory locked
# (fuzzypi_common.realtime). Measured on this 2-core machine with the recorder of the two command
# topics: ticks answered in time 0.96-0.98 -> 0.99+, latency p99 2.5 ms -> 1.3-1.7 ms (bench_realtime).
# Not used in lockstep: there nothing waits on the wall clock, and a SCHED_FIFO graph would take
# a core from everything else on a shared machine. A process of several nodes takes the highest.
/**:
  ros__parameters:
    thread_priority: 50
    # 0: idle CPUs poll instead of halting while the sim runs (PM QoS); a halted vCPU of this
    # virtual machine woke late often enough to make 1.2-1.4 % of the ticks stale. The price: the
    # idle CPUs spin for as long as the run lasts.
    cpu_wakeup_latency: 0

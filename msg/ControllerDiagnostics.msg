# Loop health of the controller, published once per diagnostics window (default 1 s).

std_msgs/Header header        # stamp: end of the window
uint64 ticks                  # ticks computed since start
uint64 missed_deadlines       # ticks since start whose period exceeded period + tolerance or whose state arrived late
uint64 invalid_state_ticks    # ticks since start commanded to 0 V because the modal state was invalid or missing
float64 window                # s, length of the window the statistics below cover
float64 period_mean           # s, mean tick period in the window
float64 period_min            # s
float64 period_max            # s
float64 period_std            # s, jitter
float64 compute_time_mean     # s, time from state arrival to command publish (estimator excluded)
float64 compute_time_p99      # s
float64 compute_time_max      # s
string[] faults               # active faults of the loop and its recorder (e.g. "recorder: disk full"); empty when healthy
uint64 refused_messages       # modal states and passages refused since start: not authenticated, implausible or malformed

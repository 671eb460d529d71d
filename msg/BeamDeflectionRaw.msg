# Laser samples between the control ticks, at the lasers' own rate: what identification needs above the
# ticks' Nyquist frequency (33.3 Hz at 15 ms). Published by sim_plant (simulation.raw_rate_hz) or a sensor
# driver whose device gives its raw samples; recorded, not on the control path (no tag: nothing steers the
# loop by it).

std_msgs/Header header        # stamp: the time of the first sample; frame_id: "beam"
uint64 tick                   # the control tick k whose interval [t_k, t_k + period) the samples cover
float64 sample_rate_hz        # samples per second of each sensor
float64[] sensor_position     # m, as BeamDeflection
float64[] deflection          # m, sample i of sensor s at [i * len(sensor_position) + s]; NaN when invalid

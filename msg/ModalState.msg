# Modal state estimated from one deflection sample (paper eq. 14): q = Psi^-1 w, q_dot = Psi^-1 w_dot.
# Published by estimator.

std_msgs/Header header        # stamp: stamp of the BeamDeflection sample it was computed from
uint64 tick                   # tick of that sample
float64[] q                   # m, modal displacements q_1..q_n (mode shapes psi_i(x) = sin(i pi x / L) are dimensionless)
float64[] q_dot               # m/s, modal velocities from the low-pass filtered derivative of the deflection
bool valid                    # false: no usable estimate this tick (the controller must command 0 V)
uint8[] sensor_index          # indices into BeamDeflection.sensor_position of the sensors used
float64[] sensor_position     # m, positions of the sensors used
string status                 # empty when valid and complete; otherwise why modes were dropped or the state is invalid
uint8[] auth                  # HMAC-SHA256 (16 bytes) of the topic and every other field, by the publishing node of the
                              # graph (movingmass_ros/auth.py); empty when security.key_file is empty
uint64 refused_samples        # deflection samples refused since start: not authenticated, tick or stamp implausible, malformed

# Beam deflection at the laser sensors: one sample per control tick (15 ms).
# Published by sim_plant (simulation) or sensor_driver (rig).

std_msgs/Header header        # stamp: sample time (end of the averaging window), not publish time; frame_id: "beam"
uint64 tick                   # control tick index k; stamp = t0 + k * period
float64[] sensor_position     # m, sensor position along the beam, measured from the left support
float64[] deflection          # m, transverse deflection at each sensor, positive up (a load pushes it negative); NaN when invalid
bool[] valid                  # per sensor: false on an error code, a non-finite value, an out-of-range value or no fresh sample
uint16[] sample_count         # per sensor: raw samples averaged into this tick (0 = stale; always 1 in simulation)
uint8[] auth                  # HMAC-SHA256 (16 bytes) of the topic and every other field, by the publishing node of the
                              # graph (movingmass_ros/auth.py); empty when security.key_file is empty

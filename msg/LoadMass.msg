# Mass of the next load, from a scale, an identifier or the operator. The controller schedules its
# time-varying gain by it (paper sec. 5.3). The light gate takes it into the next passage only when it is
# authenticated (a 5 kg mass typed by hand would make preview plan for 5 kg).

std_msgs/Header header        # stamp: time the mass was measured
uint32 passage_id             # passage it belongs to; 0 = the next passage
float64 mass                  # kg
string source                 # e.g. "scale", "operator", "sim"
uint8[] auth                  # HMAC-SHA256 (16 bytes) of the topic and every other field, by the publishing node of the
                              # graph (movingmass_ros/auth.py); empty when security.key_file is empty

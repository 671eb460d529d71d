# A load passage predicted from the two light gates (paper sec. 5.3). Published by light_gate once
# per accepted or rejected pair of gate pulses.

std_msgs/Header header                # stamp: time the passage was decided (second gate pulse, or the timeout that rejected it)
uint32 passage_id                     # running number of accepted passages, from 1; 0 on a rejected event
bool valid                            # false: rejected (see reason); the controller must not use its time base
string reason                         # empty when valid; otherwise why it was rejected
builtin_interfaces/Time gate_first_stamp   # time of the first gate pulse (zero when missing)
builtin_interfaces/Time gate_second_stamp  # time of the second gate pulse (zero when missing)
float64 speed                         # m/s, gate spacing / time between the pulses; NaN when unknown
builtin_interfaces/Time entry_stamp   # predicted time the load reaches x = 0 (left support)
builtin_interfaces/Time exit_stamp    # predicted time the load leaves at x = L: entry + t_f
float64 traverse_time                 # s, t_f = L / v
float64 mass                          # kg, load mass when known (NaN when unknown)
uint8[] auth                  # HMAC-SHA256 (16 bytes) of the topic and every other field, by the publishing node of the
                              # graph (movingmass_ros/auth.py); empty when security.key_file is empty

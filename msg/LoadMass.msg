# Mass of the next load, from a scale, an identifier or the operator. The controller schedules its
# time-varying gain by it (paper sec. 5.3).

std_msgs/Header header        # stamp: time the mass was measured
uint32 passage_id             # passage it belongs to; 0 = the next passage
float64 mass                  # kg
string source                 # e.g. "scale", "operator", "sim"

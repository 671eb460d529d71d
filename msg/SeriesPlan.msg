# A series of passages the researcher plans (`movingmass series`): one entry per passage, in the order
# the balls are rolled. The controller runs the k-th accepted passage after the plan came with
# control[k] (and no control between passages); the recorder writes entry k into that passage's bag.
# A new plan replaces the old one and starts again at its first entry. Latched (transient local).

std_msgs/Header header        # stamp: when the plan was published
string series_id              # names the series in every bag of it (e.g. "series_20261216T214500Z")
float64[] mass_kg             # planned (nominal) mass of each passage, kg
float64[] speed_m_s           # planned (nominal) speed, m/s
string[] control              # controller mode of each passage: none, ti, tv or preview
uint32[] repeat               # repeat number of each passage within its (mass, speed, control), from 1
string[] note                 # the operator's note of each passage (may be empty)
uint8[] auth                  # HMAC-SHA256 (16 bytes) of the topic and every other field (movingmass_ros/auth.py)

# Whether a node's inputs are matched: every subscription it needs has a publisher. Published by
# estimator, light_gate, controller, shaker_driver and recorder on /graph/ready (latched, one per
# node) whenever it changes; sim-run starts the plant once every node is ready.

std_msgs/Header header        # stamp: when the node saw the change (node clock)
string node                   # node name, e.g. "controller"
bool ready                    # true when waiting_for is empty
string[] waiting_for          # input topics without a matched publisher yet, e.g. "/load/passage"
uint8[] auth                  # HMAC-SHA256 (16 bytes) of the topic and every other field, by the publishing node of the
                              # graph (movingmass_ros/auth.py); empty when security.key_file is empty

# Start of a simulated run: sim-run (the observer) publishes it once every node is ready; the simulated plant
# starts its clock on it. Latched. Authenticated, so a stray or hand-typed start cannot set the plant going
# before the graph is ready.

std_msgs/Header header        # stamp: when the start was given (wall clock of the publisher)
uint8[] auth                  # HMAC-SHA256 (16 bytes) of the topic and every other field, by the publishing node of the
                              # graph (movingmass_ros/auth.py); empty when security.key_file is empty

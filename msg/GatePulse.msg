# One edge of a light gate in front of the beam (the load interrupts the beam of light).
# Published by sim_plant (simulation) or by a digital-input backend of light_gate (rig).

std_msgs/Header header        # stamp: time the load interrupted the gate (edge time, not publish time)
uint8 GATE_FIRST = 0          # the gate farther from the beam
uint8 GATE_SECOND = 1         # the gate nearer to the beam
uint8 gate                    # GATE_FIRST or GATE_SECOND
uint32 sequence               # running pulse count of this gate, for detecting lost pulses
uint8[] auth                  # HMAC-SHA256 (16 bytes) of the topic and every other field, by the publishing node of the
                              # graph (movingmass_ros/auth.py); empty when security.key_file is empty

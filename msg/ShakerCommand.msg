# Shaker voltage for one control tick. Published by controller; the shaker driver holds it for one period.

std_msgs/Header header        # stamp: stamp of the modal state (sample time) this command answers
uint64 tick                   # tick of that modal state
float64 voltage               # V, commanded amplifier input after saturation to +-u_max
float64 voltage_unsaturated   # V, the control law's value before saturation: u = -k x
uint8 MODE_NONE = 0           # no control: 0 V
uint8 MODE_TI = 1             # time-invariant LQR (paper eq. 16)
uint8 MODE_TV = 2             # time-varying finite-horizon LQR from the gain schedule (paper eq. 11-12)
uint8 MODE_PREVIEW = 3        # preview LQ of the announced load with its Kalman filter (core/preview.py)
uint8 MODE_EXCITE = 4         # the test signal on the empty beam (core/excitation.py)
uint8 requested_mode          # mode set by the operator (parameter "mode")
uint8 mode                    # law actually applied this tick (differs from requested on fallback)
string reason                 # empty when mode == requested_mode; otherwise why the fallback law was used
uint32 passage_id             # passage the gain belongs to (0 = none)
float64 schedule_mass         # kg, mass at which the schedule was interpolated (NaN unless mode is TV)
float64 schedule_speed        # m/s, measured speed the schedule was time-stretched to (NaN unless mode is TV)
float64 load_position         # m, position of the load on the beam used to index the gain (NaN when no load)
float64[] gain                # feedback gain k of u = -k x over the state [q_1..q_n, q_dot_1..q_dot_n, z]; V/m, V s/m, V/1
bool stale                    # true: 0 V because no modal state came for stale_after_s; tick repeats the last state's
                              # tick, which this command does not answer (the stamp is the time it was sent)
uint8[] auth                  # HMAC-SHA256 (16 bytes) of the topic and every other field, by the publishing node of the
                              # graph (movingmass_ros/auth.py); empty when security.key_file is empty

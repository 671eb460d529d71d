# What the shaker driver applied. Published by shaker_driver for every command it receives and every
# period the watchdog acts; in simulation sim_plant integrates "voltage" as the actuator input.

std_msgs/Header header        # stamp: the answered command's stamp (its sample time); when stale, this output's time
uint64 tick                   # tick of the command answered (or of the last one, when stale)
float64 voltage               # V, output voltage applied to the amplifier input
float64 commanded_voltage     # V, voltage of the last command applied
float64 command_age           # s, the answered command's age (its stamp to now; NaN if unstamped); stale: time since the last applied one arrived
uint8 WATCHDOG_OK = 0         # fresh commands
uint8 WATCHDOG_RAMPING = 1    # command stale: ramping the output to 0 V
uint8 WATCHDOG_TRIPPED = 2    # command stale: output held at 0 V until fresh commands return
uint8 watchdog
uint32 FAULT_STALE_COMMAND = 1     # no fresh command within the watchdog timeout
uint32 FAULT_SATURATED = 2         # command outside +-u_max, clipped
uint32 FAULT_NONFINITE_COMMAND = 4 # NaN or inf command, replaced by 0 V
uint32 FAULT_BACKEND = 8           # the output device reported an error
uint32 FAULT_LATE_COMMAND = 16     # the answered command was older than the watchdog timeout: not applied, output held
uint32 FAULT_INACTIVE = 32         # the driver is not active (lifecycle): 0 V, the command answered and not applied
uint32 faults                 # bit set of FAULT_* active in this period
string backend                # "sim" or "nidaqmx"
uint64 refused_commands       # commands refused since start: not authenticated, tick or stamp implausible, or malformed
uint8[] auth                  # HMAC-SHA256 (16 bytes) by the shaker driver (movingmass_ros/auth.py): the controller's
                              # Kalman filter and sim_plant take the applied voltage only from it

#!/usr/bin/env bash
# Late shaker commands in a realtime `ros2 launch` (one load, 0.509 kg at 0.16 m/s) while other work runs:
#   bench/roscli_late.sh params   ten concurrent `ros2 param set /controller controller.mode` mid-passage
#   bench/roscli_late.sh busy     ten busy loops for 3 s mid-passage
# Needs the ROS 2 CLI and a colcon install sourced (docs/roscli.md). Extra arguments go to the launch,
# e.g. a params_file with scheduling.fifo_priority 0 to see the normal scheduler.
set -euo pipefail
mode=${1:?params or busy}; shift
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(( $$ % 200 + 1 ))}
root=$(mktemp -d); log=$root/launch.log
ros2 launch movingmass_ros sim.launch.py mass:=0.509 speed:=0.16 control:=tv clock_mode:=realtime \
  runs_root:="$root/runs" "$@" > "$log" 2>&1 &
launch=$!
until grep -q "passage 1" "$log"; do kill -0 $launch; sleep 0.1; done     # polling the launch's output
others=()
for i in $(seq 10); do
  if [ "$mode" = params ]; then
    ros2 param set /controller controller.mode "$([ $((i % 2)) = 1 ] && echo ti || echo tv)" > /dev/null 2>&1 &
    sleep 0.25
  else
    timeout 3 python3 -c "while 1: pass" &
  fi
  others+=($!)
done
wait "${others[@]}" || true
wait $launch
ros2 daemon stop > /dev/null 2>&1 || true          # `ros2 param` started one for this domain
python3 - "$root/runs" <<'PY'
import sys
from pathlib import Path
from movingmass_ros.io.bag import read_bag
bag = next(p for p in Path(sys.argv[1]).iterdir() if p.is_dir())
statuses = [m.msg for m in read_bag(bag, ['/shaker/status'])]
late = [s for s in statuses if s.faults & 16]
print(f'{len(late)} of {len(statuses)} shaker statuses late' +
      (f', oldest command {max(s.command_age for s in late):.3f} s' if late else ''))
PY

"""The numerics import no ROS: core/ needs numpy and scipy only."""

import subprocess
import sys


def test_core_imports_without_rclpy():
    code = ('import sys, movingmass_ros.core.simulate, movingmass_ros.core.stability, movingmass_ros.params; '
            'bad = [m for m in sys.modules if m.split(".")[0] in ("rclpy", "matplotlib", "movingmass_interfaces")]; '
            'print(bad); sys.exit(1 if bad else 0)')
    res = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, check=False)
    assert res.returncode == 0, res.stdout + res.stderr

"""The graph tests share test/graph/sample_messages.py with the talker process."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

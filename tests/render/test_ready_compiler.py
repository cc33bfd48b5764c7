"""``warmup.ready_compiler`` loads Numba's CPU target (its typing registries), which the app does
in a thread while it starts, so that no later kernel load holds its window."""

from __future__ import annotations

import subprocess
import sys

SCRIPT = (
    "import sys\n"
    "from volvis.render import warmup\n"
    "assert 'numba.np.arraymath' not in sys.modules, 'loaded before'\n"
    "warmup.ready_compiler_in_background().join()\n"
    "print('numba.np.arraymath' in sys.modules)\n"
)


def test_the_cpu_target_is_loaded_in_the_background_thread():
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "True"

"""Loading a volume compiles its Numba passes in another process, one per voxel type
(``warmup.start_loading_compile``)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent(
    """
    from volvis.render import warmup
    assert not warmup.loading_cached("uint16"), "the cache starts empty"
    first = warmup.start_loading_compile("uint16")
    assert warmup.start_loading_compile("uint16") is first, "one process per voxel type"
    first.join()
    assert first.exitcode == 0 and warmup.loading_cached("uint16")
    assert warmup.start_loading_compile("uint16") is None
    assert not any(p.signatures for p in warmup.LOADING_PASSES), "nothing compiled here"
    print("ok")
    """
)


def test_the_loading_passes_compile_in_another_process_into_the_cache(tmp_path):
    env = os.environ | {"NUMBA_CACHE_DIR": str(tmp_path)}
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "ok"

"""The same numbers on every x86-64 CPU: the golden episodes and evolutions again, in a process where
numpy's SIMD loops and numba's host-specific code generation are switched off (numpy's baseline loops,
numba's generic CPU). Every hash must be the one recorded on the wide paths."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_golden_hashes_hold_with_the_wide_paths_switched_off(tmp_path):
    wide = [f for f in __cpu_dispatch__ if __cpu_features__.get(f)]
    env = dict(
        os.environ,
        NPY_DISABLE_CPU_FEATURES=" ".join(wide),
        NUMBA_CPU_NAME="generic",
        NUMBA_CPU_FEATURES="",
        NUMBA_CACHE_DIR=str(tmp_path / "numba"),
    )
    probe = subprocess.run(
        [
            sys.executable,
            "-c",
            "import numba, numpy._core._multiarray_umath as m; "
            "print(numba.config.CPU_NAME, [f for f in m.__cpu_dispatch__ if m.__cpu_features__[f]])",
        ],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    assert probe.stdout.split()[0] == "generic" and probe.stdout.strip().endswith("[]"), probe.stdout
    # the episodes and the evolutions side by side, on both cores, each compiling into a cache of its own
    runs = [
        subprocess.Popen(
            [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", target],
            cwd=ROOT,
            env=dict(env, NUMBA_CACHE_DIR=str(tmp_path / f"numba-{k}")),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for k, target in enumerate(
            (
                "tests/worker/test_golden.py::test_golden_episodes_are_bit_identical",
                "tests/services/run/test_evolution_golden.py",
            )
        )
    ]
    try:
        for run in runs:
            out, err = run.communicate(timeout=1200)
            assert run.returncode == 0, out[-4000:] + err[-2000:]
    finally:  # a failed or stuck side must not leave the other running
        for run in runs:
            if run.poll() is None:
                run.kill()
                run.wait()

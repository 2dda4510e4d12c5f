"""The import contract of ARCHITECTURE.md (api → services → worker, services → storage), read by
import-linter from pyproject.toml."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_import_contracts_hold():
    lint = Path(sys.executable).with_name("lint-imports")
    out = subprocess.run(
        [str(lint), "--config", str(ROOT / "pyproject.toml")], capture_output=True, text=True, cwd=ROOT, timeout=120
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert "8 kept, 0 broken" in out.stdout


def test_worker_imports_only_numpy_pymunk_numba_and_itself():
    # PIL for the replay pictures and ray for the task wrappers, both of which ARCHITECTURE.md puts in worker;
    # llvmlite is numba's code generator, for the calls into Chipmunk (worker/sim/native.py).
    allowed = {"numpy", "pymunk", "numba", "llvmlite", "worker", "PIL", "ray", "__future__"}
    stdlib = set(sys.stdlib_module_names)
    for path in (ROOT / "worker").rglob("*.py"):
        for line in path.read_text().splitlines():
            words = line.split()
            if len(words) >= 2 and words[0] in ("import", "from"):
                top = words[1].split(".")[0]
                assert top in allowed or top in stdlib, f"{path.relative_to(ROOT)} imports {top}"


def test_nothing_that_feeds_a_result_calls_numpys_cpu_dispatched_maths():
    # numpy's transcendental loops round differently on X86_V3 and X86_V4 hosts: worker/portable_math.py
    import re

    maths = r"(cos|sin|tan|arc\w+|hypot|exp\w*|log\w*|tanh|sinh|cosh|power|cbrt)"
    dispatched = re.compile(rf"\b(np|numpy)\.{maths}\(|from numpy import .*\b{maths}\b")
    for folder in ("worker", "services/es", "services/run"):
        for path in (ROOT / folder).rglob("*.py"):
            if path.name in ("plots.py", "render.py"):
                continue  # pictures only
            for n, line in enumerate(path.read_text().splitlines(), 1):
                assert not dispatched.search(line), f"{path.relative_to(ROOT)}:{n} calls numpy's {line.strip()}"

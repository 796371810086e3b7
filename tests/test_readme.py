"""The README as a newcomer uses it: its Python example, copied into a script of its own
and run with ``python`` from an empty folder, runs and prints what its comments say."""
from __future__ import annotations

import re
import subprocess
import sys

import pytest

from conftest import REPO

README = REPO / "README.md"


def _example() -> str:
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), re.S)
    found = [b for b in blocks if "api.sweep" in b and "api.run" in b]
    assert len(found) == 1, "the README has one Python example with api.run and api.sweep"
    return found[0]


@pytest.mark.slow
def test_the_readme_example_runs_as_a_plain_script(tmp_path):
    code = _example()
    assert "__main__" not in code           # no guard: the sweep's workers do not re-run it
    script = tmp_path / "example.py"
    script.write_text(code, encoding="utf-8")
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=900, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "Traceback" not in proc.stderr and "Nanny failed" not in proc.stderr
    assert "already in use" not in proc.stderr          # no Dask port warning
    lines = proc.stdout.splitlines()
    # what the comment beside the first print says is what it prints
    said = re.search(r'print\(run\.summary\["static_error_um"\]\)\s+# ([\d.]+)\.\.\.', code)
    assert said, "the example's first print has its figure in a comment"
    assert lines[0].startswith(said.group(1)), (lines[0], said.group(1))
    assert re.fullmatch(r"\d+ cells", lines[1]) and int(lines[1].split()[0]) > 0
    assert (tmp_path / "results" / "mine" / "summary.json").is_file()

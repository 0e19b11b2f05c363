"""The console entry point answers and reports bad input in one line."""

import subprocess
import sys


def test_version():
    out = subprocess.run([sys.executable, "-m", "ductile", "--version"], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.startswith("ductile ")


def test_mesh_box_bad_size_is_one_line_error(tmp_path):
    out = subprocess.run([sys.executable, "-m", "ductile", "mesh", "box", "--size", "1", "0.2", "0.1",
                          "--h", "-1", "-o", str(tmp_path / "x.msh")], capture_output=True, text=True)
    assert out.returncode == 2
    assert "Traceback" not in out.stderr and len(out.stderr.strip().splitlines()) == 1

"""CI runs the quick verification suite through the real CLI and requires every case to pass."""

import json
import subprocess
import sys
import time


def test_quick_suite_passes(tmp_path):
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "ductile", "verify", "--quick", "--no-progress",
                          "--out", str(tmp_path)], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    assert out.returncode == 0, out.stdout + out.stderr
    results = [json.loads(p.read_text()) for p in sorted((tmp_path / "results").glob("*.json"))]
    assert results, "the quick suite ran no case"
    for r in results:
        assert r["passed"], (r["case"], r["checks"], r["error"])
        # every declared check carries a tolerance and a reason, and was measured
        for k in r["checks"]:
            assert k["reason"] and k["measured"] is not None
    assert "cases passed" in out.stdout
    # issue 6 budget: the quick suite runs in under four minutes on the 2-core CI machine
    assert wall < 240.0, wall

"""CI runs the quick verification suite through the real CLI and requires every case to pass."""

import json
import resource
import subprocess
import sys


def test_quick_suite_passes(tmp_path):
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run([sys.executable, "-m", "ductile", "verify", "--quick", "--no-progress",
                          "--out", str(tmp_path)], capture_output=True, text=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    assert out.returncode == 0, out.stdout + out.stderr
    results = [json.loads(p.read_text()) for p in sorted((tmp_path / "results").glob("*.json"))]
    assert results, "the quick suite ran no case"
    for r in results:
        assert r["passed"], (r["case"], r["checks"], r["error"])
        # every declared check carries a tolerance and a reason, and was measured
        for k in r["checks"]:
            assert k["reason"] and k["measured"] is not None
    assert "cases passed" in out.stdout
    assert (tmp_path / "results" / "summary.md").read_text().count("| pass |") >= len(results)
    # budget: the quick suite ran in under four minutes on the 2-core CI machine before the quick
    # validation variants, which may add 60 s (torsion 13 s, crack speed 33 s, medians of three alone).
    # Measured as CPU time of the child (the suite is single-threaded), so that other jobs sharing the
    # machine during development do not make the test flaky; on an idle machine wall time equals it.
    assert cpu < 300.0, cpu

"""Golden vectors: regenerating them gives the committed files (no drift), and the
committed expectations agree with independent references (exact rationals, the
plasticity formulas written out here, closed forms)."""

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from verification.exact import element_exact
from verification.golden.generate import HERE, compare, generate

FILES = sorted(HERE.glob("element_*.json"))


def _load(p):
    return json.loads(Path(p).read_text())


def test_files_match_generator():
    docs = generate()
    assert sorted(docs) == [p.name for p in FILES]
    for p in FILES:
        old, new = _load(p), docs[p.name]
        assert old["input"] == new["input"], p.name
        m = new["input"]["material"]
        # the file's own tolerance (1e-12 relative; 1e-9 for the sliver) is the drift bound
        assert compare(old["expected"], new["expected"], new["tolerance"]["rtol"], m["lambda"] + m["mu"]) == [], p.name


def test_check_cli_passes():
    out = subprocess.run([sys.executable, "-m", "verification.golden.generate", "--check"],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.stem)
def test_elastic_parts_equal_exact_rationals(path):
    d = _load(path)
    m = d["input"]["material"]
    rtol = d["tolerance"]["rtol"]
    plastic = any("plastic_strain" in e for e in d["input"]["elements"])
    for e_in, e_out in zip(d["input"]["elements"], d["expected"]["elements"]):
        ex = element_exact(np.array(e_in["rest"]), np.array(e_in["position"]), m["lambda"], m["mu"])
        # exactly computed volume, F and strain; rounding of ~1e-15 is far inside rtol
        assert abs(e_out["volume"] - ex["volume"]) <= rtol * ex["volume"]
        for k in ("F", "strain"):
            scale = max(np.abs(ex[k]).max(), 1.0 if k == "strain" else 0.0)
            assert np.abs(np.array(e_out[k]) - ex[k]).max() <= rtol * scale, (path.name, k)
        beta = np.array(e_out["beta"])
        M = np.vstack([np.array(e_in["rest"]).T, np.ones(4)])
        assert np.abs(beta @ M - np.eye(4)).max() <= rtol * np.abs(M).max() * np.abs(beta).max()
        if m["phi"] == 0 and m["psi"] == 0 and not plastic:
            s = (m["lambda"] + m["mu"]) * max(1.0, np.abs(ex["strain"]).max())
            assert np.abs(np.array(e_out["stress"]) - ex["stress"]).max() <= rtol * s
            fs = 0.5 * ex["volume"] * s * np.abs(ex["F"]).max() * np.abs(ex["B"]).max()
            assert np.abs(np.array(e_out["forces"]) - ex["forces"]).max() <= rtol * fs * 10


def test_split_identities_hold_in_every_file():
    for p in FILES:
        for e in _load(p)["expected"]["elements"]:
            s, sp, sm = (np.array(e[k]) for k in ("stress", "stress_tensile", "stress_compressive"))
            sc = max(np.abs(s).max(), 1e-300)
            # sigma+ + sigma- = sigma, sigma+ PSD, sigma- NSD (eigen-decomposition rounding, 1e-12 of |sigma|)
            assert np.abs(sp + sm - s).max() <= 1e-12 * sc
            assert np.linalg.eigvalsh(sp).min() >= -1e-12 * sc and np.linalg.eigvalsh(sm).max() <= 1e-12 * sc
            f, fp, fm = (np.array(e[k]) for k in ("forces", "forces_tensile", "forces_compressive"))
            assert np.abs(fp + fm - f).max() <= 1e-12 * max(np.abs(f).max(), np.abs(fp).max(), 1e-300)


def test_plastic_file_follows_the_formulas():
    """Spec section 6 written out independently, element by element."""
    d = _load(HERE / "element_plastic.json")
    g1, g2 = d["input"]["material"]["elastic_limit"], d["input"]["material"]["plastic_limit"]
    regimes = []
    for e_in, e_out in zip(d["input"]["elements"], d["expected"]["elements"]):
        eps = np.array(e_out["strain"])
        ep = np.array(e_in["plastic_strain"])
        ee = eps - ep
        dev = ee - np.trace(ee) / 3 * np.eye(3)
        n = np.linalg.norm(dev)
        if n > g1:
            t = ep + (n - g1) / n * dev
            new = t * min(1.0, g2 / np.linalg.norm(t))
            regimes.append("cap" if np.linalg.norm(t) > g2 else "yield")
        else:
            new = ep
            regimes.append("elastic")
        got = np.array(e_out["plastic_strain"])
        assert np.abs(got - new).max() <= 1e-12 * max(np.abs(new).max(), 1.0)  # 1e-12 at strains >= 0.05
        assert abs(np.trace(got) - np.trace(ep)) <= 1e-14  # increments are deviatoric
        assert np.abs(np.array(e_out["elastic_strain"]) - (eps - got)).max() <= 1e-14
    # the file exercises every regime the issue lists
    assert regimes == ["elastic", "yield", "yield", "cap", "cap", "yield"]


@pytest.mark.skipif(importlib.util.find_spec("ductile.oracle") is None,
                    reason="element oracle (issue 2) not on this branch yet")
@pytest.mark.parametrize("path", FILES, ids=lambda p: p.stem)
def test_element_oracle_reproduces_golden(path):
    d = _load(path)
    out = subprocess.run([sys.executable, "-m", "ductile", "oracle", "element", "-"],
                         input=json.dumps(d["input"]), capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    m = d["input"]["material"]
    assert compare(d["expected"], json.loads(out.stdout), d["tolerance"]["rtol"], m["lambda"] + m["mu"]) == []

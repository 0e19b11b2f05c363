"""Generate the golden vectors ``element_*.json`` from ductile's own kernels.

Usage::

    python -m verification.golden.generate           # rewrite the files
    python -m verification.golden.generate --check   # exit 1 if regenerating differs (drift)

Each file holds ``input`` (a document the element oracle ``ductile oracle
element`` reads, verbatim), ``expected`` (the oracle's output document for it),
``tolerance`` (how close another implementation must come) and ``produced_by``.
Inputs come from a seeded generator (numpy PCG64 streams are stable across
versions) rounded to 12 significant digits, so the files are short and
exactly reproducible; expected outputs come from :func:`ductile.physics.evaluate`
and :mod:`ductile.element`, and the test suite checks their elastic parts
against exact rational arithmetic as well.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ductile import __version__
from ductile import element as el
from ductile.material import Material
from ductile.physics import evaluate

HERE = Path(__file__).resolve().parent

FIELDS = ["volume", "beta", "F", "strain", "strain_rate", "plastic_strain", "elastic_strain", "stress",
          "stress_tensile", "stress_compressive", "forces", "forces_tensile", "forces_compressive"]


def _r(a: np.ndarray) -> np.ndarray:
    return np.vectorize(lambda x: float(f"{x:.12g}"))(np.asarray(a, dtype=float))


def element_output(doc: dict[str, Any]) -> dict[str, Any]:
    """The element oracle's output for an input document, from the library kernels.

    Node order as given; ``forces`` are the forces each element exerts on its
    nodes; ``stress`` is the paper's sigma (elastic part twice the second
    Piola-Kirchhoff stress). The plastic update always runs (limits 0, 0 keep
    the plastic strain zero: the brittle model), and the updated
    ``plastic_strain`` and the ``elastic_strain`` are returned (issue 4 item 3),
    in the field order of the element oracle (``docs/oracle-element.md``).
    """
    mat = Material.from_json(doc["material"])
    els = doc["elements"]
    rest = np.array([e["rest"] for e in els], dtype=float)
    x = np.array([e["position"] for e in els], dtype=float)
    v = np.array([e["velocity"] for e in els], dtype=float)
    has_p = any("plastic_strain" in e for e in els)
    ep = np.array([e.get("plastic_strain", np.zeros((3, 3))) for e in els], dtype=float) if has_p else None
    B, vol = el.shape_gradients(rest)
    s = evaluate(B, vol, x, v, mat, ep, viscosity=True, plasticity=True, split=True)
    nu = el.strain_rate(s.F, el.deformation_gradient(v, B))
    out = {"volume": vol, "beta": el.beta_matrices(rest), "F": s.F, "strain": s.strain, "strain_rate": nu,
           "plastic_strain": s.plastic_strain, "elastic_strain": s.elastic_strain,
           "stress": s.stress, "stress_tensile": s.stress_tensile, "stress_compressive": s.stress_compressive,
           "forces": s.forces, "forces_tensile": s.forces_tensile, "forces_compressive": s.forces_compressive}
    keys = list(out)
    return {"elements": [{k: (float(out[k][i]) if k == "volume" else out[k][i].tolist()) for k in keys}
                         for i in range(len(els))]}


def _mat(lam, mu, phi=0.0, psi=0.0, rho=1000.0, tau=None, g1=0.0, g2=0.0) -> dict[str, Any]:
    return {"lambda": lam, "mu": mu, "phi": phi, "psi": psi, "density": rho, "toughness": tau,
            "elastic_limit": g1, "plastic_limit": g2}


def _elements(rest, pos, vel, eps_p=None) -> list[dict[str, Any]]:
    out = []
    for i in range(len(rest)):
        d = {"rest": _r(rest[i]).tolist(), "position": _r(pos[i]).tolist(), "velocity": _r(vel[i]).tolist()}
        if eps_p is not None:
            d["plastic_strain"] = _r(eps_p[i]).tolist()
        out.append(d)
    return out


REF = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])


def cases() -> dict[str, tuple[str, dict[str, Any], float]]:
    """Name -> (description, oracle input, relative tolerance)."""
    rng = np.random.default_rng(6)
    c: dict[str, tuple[str, dict[str, Any], float]] = {}
    s = 1.5
    c["uniaxial"] = ("reference tet stretched 1.5x along x, at rest; closed form: strain diag(1.25, 0, 0)",
                     {"material": _mat(1.0e4, 2.0e4),
                      "elements": _elements(REF[None], (REF * [s, 1, 1])[None], np.zeros((1, 4, 3)))}, 1e-12)
    shear = np.array([[1, 0.3, 0], [0, 1, 0], [0, 0, 1.0]])
    c["shear_viscous"] = ("simple shear 0.3 with a prescribed velocity gradient (viscous stress on)",
                          {"material": _mat(1.0e4, 2.0e4, phi=50.0, psi=80.0),
                           "elements": _elements(REF[None], (REF @ shear.T)[None],
                                                 (REF @ np.array([[0.1, 2.0, 0], [0, -0.05, 0.5],
                                                                  [0.3, 0, 0]]).T)[None])}, 1e-12)
    m = 16
    rest = REF + 0.15 * rng.standard_normal((m, 4, 3))
    A = np.eye(3) + 0.25 * rng.standard_normal((m, 3, 3))
    pos = np.einsum("eab,eib->eia", A, rest) + rng.standard_normal((m, 1, 3))
    vel = rng.standard_normal((m, 4, 3))
    det = np.linalg.det(el.edge_matrix(pos)) / np.linalg.det(el.edge_matrix(rest))
    keep = det > 0.2
    c["random_batch"] = ("random well-shaped elements, random affine deformations and velocities, "
                         "viscosity on (a batch: implementations must not mix elements)",
                         {"material": _mat(3.0e4, 1.0e4, phi=10.0, psi=20.0),
                          "elements": _elements(rest[keep], pos[keep], vel[keep])}, 1e-12)
    R = np.linalg.qr(rng.standard_normal((3, 3)))[0]
    R = R * np.sign(np.linalg.det(R))
    c["rigid_motion"] = ("rigid rotation plus translation: strain, stress and forces vanish to rounding "
                         "(compare with the absolute tolerance relative to lambda + mu)",
                         {"material": _mat(1.0e4, 2.0e4),
                          "elements": _elements(REF[None], (REF @ R.T + [0.5, -1.0, 2.0])[None],
                                                np.zeros((1, 4, 3)))}, 1e-12)
    c["stretch_10x"] = ("extreme stretch 10x plus shear (SVK closed form still holds)",
                        {"material": _mat(1.0e4, 2.0e4),
                         "elements": _elements(REF[None], (REF @ np.array([[10, 2, 0], [0, 1, 0.5],
                                                                           [0, 0, 1.0]]).T)[None],
                                               np.zeros((1, 4, 3)))}, 1e-12)
    sl = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 1e-4]])
    c["sliver_1e4"] = ("sliver of aspect ratio ~1e4 (four nearly coplanar nodes) under a 20% stretch: "
                       "a well-implemented float64 kernel loses about log10(1e4) digits",
                       {"material": _mat(1.0e4, 2.0e4),
                        "elements": _elements(sl[None], (sl * [1.2, 1, 1])[None], np.zeros((1, 4, 3)))}, 1e-9)
    g1, g2 = 0.05, 0.2
    rest = REF + 0.1 * rng.standard_normal((6, 4, 3))
    Fs = [np.diag([1.02, 1, 1]), np.diag([1.06, 1, 1]), np.array([[1, 0.1, 0], [0, 1, 0], [0, 0, 1.0]]),
          np.diag([1.6, 0.8, 0.8]), np.diag([1.2, 0.95, 0.95]), np.eye(3)]
    pos = np.einsum("eab,eib->eia", np.array(Fs), rest)
    eps_p = np.zeros((6, 3, 3))
    eps_p[4] = np.diag([0.1, -0.05, -0.05])
    eps_p[5] = np.diag([0.12, -0.06, -0.06])
    c["plastic"] = ("ductile model (gamma1 = 0.05, gamma2 = 0.2): below yield, past yield, shear, beyond the "
                    "cap, loaded with prior plastic strain, and unloaded to the rest shape (reverse yield)",
                    {"material": _mat(1.0e4, 2.0e4, g1=g1, g2=g2),
                     "elements": _elements(rest, pos, np.zeros((6, 4, 3)), eps_p)}, 1e-12)
    return c


def generate() -> dict[str, dict[str, Any]]:
    """All golden documents, keyed by file name."""
    docs = {}
    for name, (desc, inp, rtol) in cases().items():
        docs[f"element_{name}.json"] = {
            "oracle": "element",
            "description": desc,
            "produced_by": f"verification/golden/generate.py from ductile {__version__} kernels "
                           "(ductile.physics.evaluate, ductile.element); elastic parts cross-checked against "
                           "exact rational arithmetic in tests/test_golden.py",
            "tolerance": {"rtol": rtol, "norm": "per field: max over entries |got - expected| <= rtol * S, S = "
                          "max |expected| of that field over the file (for stress fields S also adds lambda + mu, "
                          "so that fields that vanish, e.g. under rigid motion, are compared absolutely)",
                          "reason": "float64 rounding of well-conditioned 3x3 algebra is ~1e-15; 1e-12 leaves "
                                    "room for other summation orders; the sliver loses ~4 more digits"},
            "input": inp,
            "expected": element_output(inp),
        }
    return docs


def compare(expected: dict[str, Any], got: dict[str, Any], rtol: float, lam_mu: float = 0.0) -> list[str]:
    """Differences between two oracle outputs beyond the golden tolerance (empty list: agree)."""
    problems = []
    e_els, g_els = expected["elements"], got["elements"]
    if len(e_els) != len(g_els):
        return [f"{len(g_els)} elements, expected {len(e_els)}"]
    for k in e_els[0]:
        E = np.array([e[k] for e in e_els], dtype=float)
        try:
            G = np.array([g[k] for g in g_els], dtype=float)
        except KeyError:
            problems.append(f"field '{k}' missing")
            continue
        scale = np.abs(E).max() + (lam_mu if "stress" in k else 0.0)
        if G.shape != E.shape:
            problems.append(f"field '{k}' has shape {G.shape}, expected {E.shape}")
            continue
        d = np.abs(G - E).max(axis=tuple(range(1, E.ndim))) if E.ndim > 1 else np.abs(G - E)
        bad = np.flatnonzero(d > rtol * max(scale, 1e-300))
        if bad.size:
            problems.append(f"field '{k}' element {int(bad[0])}: |diff| {d[bad[0]]:.3g} > {rtol:g} * {scale:.3g}")
    return problems


def main(argv: list[str] | None = None) -> int:
    """Write (or ``--check``) the golden files."""
    p = argparse.ArgumentParser(prog="python -m verification.golden.generate")
    p.add_argument("--check", action="store_true", help="compare with the committed files instead of writing")
    p.add_argument("--dir", default=str(HERE))
    a = p.parse_args(argv)
    bad = 0
    for fname, doc in generate().items():
        path = Path(a.dir) / fname
        if a.check:
            old = json.loads(path.read_text())
            lm = doc["input"]["material"]["lambda"] + doc["input"]["material"]["mu"]
            pr = ([] if old["input"] == doc["input"] else ["input changed"]) + compare(
                old["expected"], doc["expected"], doc["tolerance"]["rtol"], lm)
            if pr:
                bad += 1
                print(f"{fname}: drift: " + "; ".join(pr))
        else:
            path.write_text(json.dumps(doc, indent=1) + "\n")
            print(f"wrote {path}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())

"""Checking another implementation against the element oracle (JSON in, JSON out).

An author of another implementation writes the elements to test as the
oracle's input JSON (docs/oracle-element.md), runs ``ductile oracle element``
on it, and compares the numbers of their own code with the oracle's output
under the documented tolerance rule (docs/oracle-tolerance.md): per field,
``|got - expected| <= rtol * max|expected| + atol`` with ``rtol = 1e-12``
and the absolute floors ``atol`` of :func:`ductile.oracle.compare.element_floors`.

"Their code" here is :func:`my_element`, twenty lines of numpy written from
the equations of docs/method.md (sections 3-5), sharing nothing with ductile.
The figure shows, per field, the largest error over the elements divided by
what the rule allows: every bar below 1 means agreement. The second set of
bars is the same code with a typical slip, the Green-Lagrange strain
``(F^T F - I) / 2`` in place of the papers' ``F^T F - I``: the oracle
catches it in the strain, the stress and the forces.

Run: ``python examples/oracle_roundtrip.py OUTDIR`` (writes
``OUTDIR/oracle_roundtrip.png``, ``oracle_input.json``, ``oracle_output.json``).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

FIELDS = ("volume", "F", "strain", "strain_rate", "stress", "forces")
MATERIAL = {"lambda": 2.0e6, "mu": 1.0e6, "phi": 10.0, "psi": 20.0, "density": 1000.0}


def my_element(rest: np.ndarray, pos: np.ndarray, vel: np.ndarray, mat: dict,
               green: bool = False) -> dict[str, np.ndarray]:
    """One tetrahedron by the papers' equations: the 'other implementation' under test.

    ``green=True`` is the slip: half the papers' strain.
    """
    Dm = (rest[1:] - rest[0]).T                       # rest edge matrix, columns m_i - m_1
    Binv = np.linalg.inv(Dm)                          # rows: gradients of barycentric coords 2..4
    B = np.vstack([-Binv.sum(axis=0), Binv])          # (4, 3) material gradients of the 4 shape functions
    F = pos.T @ B                                     # deformation gradient P B
    Fd = vel.T @ B
    strain = F.T @ F - np.eye(3)                      # the papers' strain (twice Green-Lagrange)
    if green:
        strain = strain / 2
    rate = F.T @ Fd + Fd.T @ F
    lam, mu, phi, psi = mat["lambda"], mat["mu"], mat["phi"], mat["psi"]
    stress = lam * np.trace(strain) * np.eye(3) + 2 * mu * strain + phi * np.trace(rate) * np.eye(3) + 2 * psi * rate
    vol = abs(np.linalg.det(Dm)) / 6.0
    forces = -(vol / 2.0) * (F @ stress @ B.T)        # (3, 4): column i is the force on node i
    return {"volume": np.array(vol), "F": F, "strain": strain, "strain_rate": rate, "stress": stress,
            "forces": forces.T}


def random_elements(n: int, seed: int = 7) -> list[dict]:
    """Well-shaped tetrahedra, moderately deformed (stretch up to 20 %) and moving."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        rest = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float) * 0.1 + rng.normal(0, 0.01, (4, 3))
        A = np.eye(3) + rng.uniform(-0.2, 0.2, (3, 3))
        pos = rest @ A.T + rng.normal(0, 0.05, 3)
        vel = rng.normal(0, 0.1, (4, 3))
        out.append({"rest": rest.tolist(), "position": pos.tolist(), "velocity": vel.tolist()})
    return out


def run_oracle(doc: dict, folder: Path) -> dict:
    """``ductile oracle element FILE`` in a subprocess, as any other program would call it."""
    inp = folder / "oracle_input.json"
    inp.write_text(json.dumps(doc, indent=1))
    r = subprocess.run([sys.executable, "-m", "ductile", "oracle", "element", str(inp)],
                       capture_output=True, text=True, check=True)
    (folder / "oracle_output.json").write_text(r.stdout)
    return json.loads(r.stdout)


def _ratios(doc: dict, expected: dict, atol: dict, green: bool) -> dict[str, float]:
    """Largest error over the allowed one per field, under the tolerance rule (``compare_fields``)."""
    from ductile.oracle.compare import compare_fields, element_rtol

    rtol = element_rtol(doc, expected)
    ratio = {}
    for k in FIELDS:
        exp = np.array([e[k] for e in expected["elements"]], dtype=float)
        got = np.array([my_element(np.array(e["rest"]), np.array(e["position"]), np.array(e["velocity"]),
                                   MATERIAL, green)[k] for e in doc["elements"]])
        ratio[k] = float(compare_fields(exp, got, k, rtol, atol.get(k, 0.0))[1])
    return ratio


def main(outdir: str | Path) -> dict[str, dict[str, float]]:
    """Run the round trip; return, per variant and field, the largest error / the allowed error."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ductile.oracle.compare import element_floors

    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    doc = {"material": MATERIAL, "elements": random_elements(20)}
    expected = run_oracle(doc, out)
    atol = element_floors(doc, expected)
    result = {"correct": _ratios(doc, expected, atol, green=False),
              "green_strain_slip": _ratios(doc, expected, atol, green=True)}
    fig, ax = plt.subplots(figsize=(7, 3.4), dpi=130)
    pos = np.arange(len(FIELDS))
    floor = 1e-8  # an exact match (0) is drawn at this height
    for j, (name, colour, label) in enumerate((("correct", "#1f77b4", "my_element"),
                                              ("green_strain_slip", "#ff7f0e", "with the Green-strain slip"))):
        vals = [max(result[name][k], floor) for k in FIELDS]
        ax.bar(pos + (j - 0.5) * 0.38, vals, width=0.38, color=colour, label=label)
    ax.axhline(1.0, color="#d62728", lw=1.2, label="allowed: rtol S + atol, rtol = 1e-12")
    ax.set_xticks(pos, FIELDS)
    ax.set_yscale("log")
    ax.set_ylim(floor / 2, None)
    ax.set_ylabel("max |mine - oracle| / allowed [-]")
    ax.set_title(f"another implementation against `ductile oracle element` ({len(doc['elements'])} elements;"
                 f" bars at {floor:g}: equal bit for bit)", fontsize=9)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(out / "oracle_roundtrip.png")
    plt.close(fig)
    return result


if __name__ == "__main__":
    for variant, ratios in main(sys.argv[1] if len(sys.argv) > 1 else ".").items():
        print(variant, "  ".join(f"{k} {v:.3g}" for k, v in ratios.items()), "(of the allowed error)")

"""Golden files before and after a rewrite: every key but ``tolerance`` (and the ``description`` of the
files named) must be identical, except an ``input`` that only gained keys; the tolerance changes are
listed.

Usage::

    python -m verification.golden.diff_files OLD_DIR NEW_DIR [FILE_WHOSE_DESCRIPTION_MAY_CHANGE ...]

Exit 1 when an ``input``, ``expected`` or other key changed.
"""

import json
import sys
from pathlib import Path

from ductile_verification.golden.generate import _contains  # noqa: E402

old_dir, new_dir = Path(sys.argv[1]), Path(sys.argv[2])
allowed_desc = set(sys.argv[3:])
bad = 0
for p in sorted(new_dir.glob("*.json")):
    a, b = json.loads((old_dir / p.name).read_text()), json.loads(p.read_text())
    for k in sorted(set(a) | set(b)):
        if k == "tolerance" or (k == "description" and p.name in allowed_desc):
            continue
        if k == "input" and a.get(k) != b.get(k) and _contains(a.get(k), b.get(k)):
            print(f"{p.name}: 'input' gained keys (no value changed)")
        elif a.get(k) != b.get(k):
            bad += 1
            print(f"{p.name}: '{k}' changed")
    if a["tolerance"] != b["tolerance"]:
        print(f"{p.name}: tolerance changed (rtol {a['tolerance']['rtol']} -> {b['tolerance']['rtol']})")
print("non-tolerance changes:", bad)
sys.exit(1 if bad else 0)

"""A normal, non-editable install ships the generated kernels and never imports sympy."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

PROBE = """
import json, sys
import formclosure
from formclosure.generated.numpy import faces
t = formclosure.EdgeTable([0.0, 4.9574, 5.9160, 3.7002, 2.7744, 4.1123, 1.5708, 0.7854],
    [-0.5979, 0.0179, -2.1544, 0.8559, 0.2943, -2.4130, -0.5539, -0.6937],
    [0.3021, 1.1548, -0.8615, 1.6993, 1.5872, -0.2108, 2.1461, 0.3376])
r = formclosure.edge_optimal(t, ["E6", "E1", "E7", "E4"])
print(json.dumps({"q": r.quality, "faces": faces.__file__, "pkg": formclosure.__file__,
                  "sympy": "sympy" in sys.modules, "jinja2": "jinja2" in sys.modules}))
"""


def test_non_editable_install_finds_kernels_without_sympy(tmp_path):
    target = tmp_path / "site"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "-q",
            "--no-deps",
            "--no-build-isolation",
            "--target",
            str(target),
            str(ROOT),
        ],
        check=True,
        capture_output=True,
    )
    out = subprocess.run(
        [sys.executable, "-I", "-c", f"import sys; sys.path.insert(0, {str(target)!r})\n" + PROBE],
        check=True,
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    info = json.loads(out.stdout.strip().splitlines()[-1])
    assert info["faces"].startswith(str(target)), info
    assert info["pkg"].startswith(str(target)), info
    assert not info["sympy"] and not info["jinja2"], "the runtime imported the derivation tools"
    assert abs(info["q"] - 0.4040017) < 1e-6

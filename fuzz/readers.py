"""Coverage-guided fuzzing of the part readers (atheris): ``make fuzz`` runs each format for a
few minutes.  Every input must give a part or one typed error (``FormClosureError``) — any
other exception is a crash, which atheris saves as ``crash-*`` beside the corpus; each crash
found becomes a test in ``tests/test_hostile_files.py``.

    python fuzz/readers.py json [atheris / libFuzzer options, e.g. -max_total_time=60 corpus/]
"""

from __future__ import annotations

import os
import sys
import tempfile
import warnings
from pathlib import Path

FORMATS = ("json", "csv", "wkt", "geojson", "svg", "dxf")
ROOT = Path(__file__).resolve().parent.parent


def seeds(fmt: str) -> list[Path]:
    """The files of this format that ship with the project: the fuzzer's starting corpus."""
    found = [
        *ROOT.joinpath("examples").glob(f"*.{fmt}"),
        *ROOT.joinpath("fuzz", "seeds").glob(f"*.{fmt}"),
        *ROOT.joinpath("tests").rglob(f"*.{fmt}"),
    ]
    return sorted(p for p in found if p.stat().st_size <= 1 << 20)


def check(data: bytes, fmt: str, workdir: str) -> None:
    """Read ``data`` as a part file of format ``fmt``: a part, or one typed error."""
    import formclosure as fc
    from formclosure.readers import read_part

    path = os.path.join(workdir, f"part.{fmt}")
    with open(path, "wb") as f:
        f.write(data)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            part, notes = read_part(path)
            if isinstance(part, fc.Polygon):
                part.edge_table()
        except fc.FormClosureError as exc:
            text = str(exc)
            assert text and "\n" not in text, repr(text)  # one line


def main(argv: list[str]) -> None:
    import atheris

    if len(argv) < 2 or argv[1] not in FORMATS:
        sys.exit(f"usage: python fuzz/readers.py {{{','.join(FORMATS)}}} [libFuzzer options]")
    fmt = argv[1]
    workdir = tempfile.mkdtemp(prefix=f"formclosure-fuzz-{fmt}-")
    with atheris.instrument_imports():
        import formclosure  # noqa: F401
        import formclosure.readers  # noqa: F401

    atheris.Setup([argv[0], *argv[2:]], lambda data: check(data, fmt, workdir))
    atheris.Fuzz()


if __name__ == "__main__":
    main(sys.argv)

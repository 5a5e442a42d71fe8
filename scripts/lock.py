"""Rewrite constraints.txt: the newest versions of the project's dependencies that install on
Python 3.12 (the Lambda runtime, and what `make` prefers) and on 3.11 (the oldest supported).

Each Python gets a throw-away venv with ``pip install '.[dev]'`` and no constraints; a package
whose version differs between the two gets one pin per Python (an environment marker). Then
re-measure what the README reports: the pins are what its figures were measured with.

    python3 scripts/lock.py [--out constraints.txt]
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# Where the oldest Python gets older releases (marker boundary), and what is not pinned.
SPLIT = "3.12"
UNPINNED = {"pip", "setuptools", "wheel", "cvadvisory"}


def _python(version: str) -> str:
    found = subprocess.run(
        [str(ROOT / "scripts" / "find-python.sh"), version], capture_output=True, text=True
    )
    if found.returncode != 0:
        raise SystemExit(f"lock: no Python {version} found")
    return found.stdout.strip()


def freeze(version: str) -> dict[str, str]:
    """name -> version installed by ``pip install '.[dev]'`` in a fresh venv of ``version``."""
    with tempfile.TemporaryDirectory(prefix=f"lock-{version}-") as tmp:
        venv = Path(tmp) / "venv"
        subprocess.run([_python(version), "-m", "venv", str(venv)], check=True)
        pip = [str(venv / "bin" / "python"), "-m", "pip"]
        subprocess.run([*pip, "install", "-q", "--upgrade", "pip"], check=True)
        subprocess.run([*pip, "install", "-q", f"{ROOT}[dev]"], check=True)
        out = subprocess.run(
            [*pip, "freeze", "--all"], check=True, capture_output=True, text=True
        ).stdout
    pins: dict[str, str] = {}
    for line in out.splitlines():
        name, sep, ver = line.partition("==")
        if sep and name.lower() not in UNPINNED:
            pins[name] = ver
    return pins


def merge(old: dict[str, str], new: dict[str, str]) -> list[str]:
    """One line per package; two, with markers, where ``old`` (3.11) and ``new`` differ."""
    lines = []
    for name in sorted(set(old) | set(new), key=str.lower):
        if old.get(name) == new.get(name):
            lines.append(f"{name}=={new[name]}")
            continue
        if name in old:
            lines.append(f'{name}=={old[name]}; python_version < "{SPLIT}"')
        if name in new:
            lines.append(f'{name}=={new[name]}; python_version >= "{SPLIT}"')
    return lines


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "constraints.txt")
    args = parser.parse_args()
    path: Path = args.out
    header = []
    if path.exists():  # keep the file's explanation
        header = [ln for ln in path.read_text().splitlines() if ln.startswith("#")]
    lines = merge(freeze("3.11"), freeze(SPLIT))
    path.write_text("\n".join(header + lines) + "\n")
    print(f"lock: {len(lines)} pins -> {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

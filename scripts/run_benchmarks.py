"""Run the benchmark scripts and write their printed output into docs/benchmarks.md.

Every figure in docs/benchmarks.md is what a script printed, with the command that gives it:

    uv run python scripts/run_benchmarks.py            # all benchmarks
    uv run python scripts/run_benchmarks.py voxel sim  # only those whose file name contains a word

Benchmarks run one after another; run this on a quiet machine.
"""

from __future__ import annotations

import os
import platform
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from evstereo.fileio import write_text_atomic  # noqa: E402

OUT = ROOT / "docs" / "benchmarks.md"
SECTION = re.compile(r"^<!-- bench:(?P<name>[\w.-]+) -->$.*?^<!-- /bench -->$", re.M | re.S)


def machine() -> str:
    return f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"


def run_one(script: Path) -> str:
    command = f"uv run python benchmarks/{script.name}"
    start = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, str(script)], cwd=ROOT, capture_output=True, text=True, check=False
    )
    minutes = (time.perf_counter() - start) / 60
    output = proc.stdout.strip() or "(no output)"
    if proc.returncode:
        output += f"\n(exit code {proc.returncode})\n{proc.stderr.strip()[-2000:]}"
    docstring = script.read_text(encoding="utf-8").split('"""')[1].strip()
    doc = " ".join(docstring.split("\n\n")[0].split())
    return (
        f"<!-- bench:{script.stem} -->\n## {script.stem}\n\n{doc}\n\n"
        f"`{command}` ({time.strftime('%Y-%m-%d')}, {machine()}, {minutes:.1f} min):\n\n"
        f"```\n{output}\n```\n<!-- /bench -->"
    )


def main(argv: list[str]) -> int:
    scripts = sorted((ROOT / "benchmarks").glob("bench_*.py"))
    if argv:
        scripts = [s for s in scripts if any(word in s.name for word in argv)]
    old = OUT.read_text(encoding="utf-8") if OUT.exists() else ""
    sections = {m.group("name"): m.group(0) for m in SECTION.finditer(old)}
    for script in scripts:
        print(f"running {script.name} ...", flush=True)
        sections[script.stem] = run_one(script)
    header = (
        "# Benchmarks\n\nWritten by `uv run python scripts/run_benchmarks.py`: each section is the "
        "verbatim output of one script under `benchmarks/`, with the command and the machine. "
        "Do not edit by hand.\n\n"
        "Figures measured elsewhere by their own scripts: the generation time of each shipped "
        "synthetic-data config ([synthetic-data.md](synthetic-data.md#generation-times)), the "
        "training cost of each Table 1 row ([results.md](results.md)).\n"
    )
    body = "\n\n".join(sections[name] for name in sorted(sections))
    write_text_atomic(OUT, header + "\n" + body + "\n")
    print(f"wrote {OUT.relative_to(ROOT)} ({len(sections)} sections)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))

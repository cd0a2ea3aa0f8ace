"""Stereo net speed on the CPU: forward and forward+backward seconds per batch, parameter counts.

For each net (``aanet``, ``deeppruner``) and size (``cpu``, ``paper``), modality-specific
features, an image / reconstruction (1 channel each) input pair:

- ``fwd``: ``net.eval()`` under ``torch.no_grad()``;
- ``fwd+bwd``: ``net.train()``, the sum of the pyramid's means back-propagated (the cost of a
  supervised step without the optimizer);

at 128x160 with batch 4 (the CPU training crop) and 260x346 with batch 1 (the DAVIS346 frame).
Wall seconds and process CPU seconds are both reported: on a loaded machine the wall figures
swing by several times, the CPU seconds much less (with ``--threads 1`` they are the compute).
Weights are random (speed does not depend on them). Each figure is the median (and best) of
``--repeats`` timed calls after one warm-up; the machine may be shared, so the load average is
printed beside them.

    uv run python benchmarks/bench_stereo.py                   # print
    uv run python benchmarks/bench_stereo.py --write-docs      # also update docs/networks.md
    uv run python benchmarks/bench_stereo.py --sizes cpu --threads 1
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from evstereo.fileio import write_text_atomic  # noqa: E402
from evstereo.stereo import build_from_name  # noqa: E402

SHAPES = ((4, 128, 160), (1, 260, 346))
DOC = ROOT / "docs" / "networks.md"
BEGIN, END = "<!-- bench_stereo:begin -->", "<!-- bench_stereo:end -->"


def seconds(call: Callable[[], object], repeats: int) -> tuple[list[float], list[float]]:
    """Wall and process-CPU seconds of ``repeats`` calls of ``call`` after one warm-up call."""
    call()
    wall, cpu = [], []
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        call()
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    return wall, cpu


def bench(name: str, size: str, repeats: int) -> list[dict[str, object]]:
    torch.manual_seed(0)
    net = build_from_name(name, size=size)
    rows = []
    for batch, height, width in SHAPES:
        g = torch.Generator().manual_seed(0)
        left = torch.rand(batch, 1, height, width, generator=g)
        right = torch.rand(batch, 1, height, width, generator=g)

        def forward(left: torch.Tensor = left, right: torch.Tensor = right) -> None:
            net.eval()
            with torch.no_grad():
                net(left, right)

        def forward_backward(left: torch.Tensor = left, right: torch.Tensor = right) -> None:
            net.train()
            net.zero_grad(set_to_none=True)
            out = net(left, right)
            sum(d.mean() for d in out.pyramid).backward()

        fwd, _ = seconds(forward, repeats)
        bwd, bwd_cpu = seconds(forward_backward, repeats)
        rows.append(
            {
                "net": name,
                "size": size,
                "params": net.num_parameters(),
                "input": f"{batch}x{height}x{width}",
                "fwd": fwd,
                "fwd_bwd": bwd,
                "fwd_bwd_cpu": bwd_cpu,
            }
        )
        print(f"  {name}-{size} {batch}x{height}x{width} done", file=sys.stderr)
    return rows


def table(rows: list[dict[str, object]]) -> str:
    def fmt(times: object) -> str:
        assert isinstance(times, list)
        return f"{statistics.median(times):.3f} ({min(times):.3f})"

    lines = [
        "| net | size | parameters | input (N x H x W) | fwd s/batch | fwd+bwd s/batch "
        "| fwd+bwd batches/s | fwd+bwd CPU s |",
        "|---|---|---:|---|---:|---:|---:|---:|",
    ]
    for r in rows:
        rate = 1.0 / statistics.median(r["fwd_bwd"])  # type: ignore[arg-type]
        lines.append(
            f"| {r['net']} | {r['size']} | {r['params']:,} | {r['input']} | {fmt(r['fwd'])} "
            f"| {fmt(r['fwd_bwd'])} | {rate:.2f} | {fmt(r['fwd_bwd_cpu'])} |"
        )
    return "\n".join(lines)


def parameter_table() -> str:
    """Parameter counts of every preset, shared and modality-specific (no timing)."""
    lines = ["| net | size | shared | modality_specific |", "|---|---|---:|---:|"]
    for name in ("aanet", "deeppruner"):
        for size in ("cpu", "paper"):
            counts = [
                build_from_name(name, size=size, feature_sharing=s).num_parameters()
                for s in ("shared", "modality_specific")
            ]
            lines.append(f"| {name} | {size} | {counts[0]:,} | {counts[1]:,} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nets", nargs="+", default=["aanet", "deeppruner"])
    parser.add_argument("--sizes", nargs="+", default=["cpu", "paper"])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=None, help="torch intra-op threads")
    parser.add_argument("--write-docs", action="store_true", help=f"update {DOC.name}")
    args = parser.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    load_before = os.getloadavg()
    rows = [r for n in args.nets for s in args.sizes for r in bench(n, s, args.repeats)]
    load_after = os.getloadavg()
    command = "uv run python benchmarks/bench_stereo.py " + " ".join(
        a for a in (argv if argv is not None else sys.argv[1:]) if a != "--write-docs"
    )
    text = "\n".join(
        [
            f"Command: `{command.strip()}`  ",
            f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
            f"torch {torch.__version__}, {torch.get_num_threads()} threads; load average "
            f"{load_before[0]:.1f} before, {load_after[0]:.1f} after (a shared machine: "
            "figures are noisy).  ",
            f"Median (best) of {args.repeats} calls after one warm-up; modality-specific "
            "features, 1-channel image / reconstruction inputs. Wall seconds, except the last "
            "column: process CPU seconds (all threads), which depend less on the other "
            "processes of a shared machine.",
            "",
            table(rows),
            "",
            "Parameters of every preset:",
            "",
            parameter_table(),
        ]
    )
    print(text)
    if args.write_docs:
        doc = DOC.read_text(encoding="utf-8")
        start, stop = doc.index(BEGIN) + len(BEGIN), doc.index(END)
        write_text_atomic(DOC, doc[:start] + "\n" + text + "\n" + doc[stop:])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

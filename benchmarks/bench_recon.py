"""Reconstruction speed: FireNet, E2VID and the high-pass filter, frames per second on the CPU.

Each frame is one recurrent step at 260x346 (the DAVIS346 size): a 5-bin voxel grid in, an
image out, the state carried to the next step. The nets have random weights (speed does not
depend on the values). ``filter (voxel)`` is :meth:`FilterReconstructor.step`;
``filter (events)`` is the exact event-driven path (:func:`integrate_events` plus the image
mapping) on 20,000 events per frame. ``+jit`` rows are the same nets traced with
``torch.jit.trace`` + ``freeze`` + ``optimize_for_inference`` (oneDNN fusions), a deployment
option outside the library. Each figure is the median (and best) of several timed runs of
``--steps`` frames; the machine may be shared, so the load average is printed beside them.

    uv run python benchmarks/bench_recon.py                  # print
    uv run python benchmarks/bench_recon.py --write-docs     # also update docs/reconstruction.md
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from evstereo.devices import cpu_bfloat16_units  # noqa: E402
from evstereo.fileio import write_text_atomic  # noqa: E402
from evstereo.recon import FilterConfig, build  # noqa: E402
from evstereo.recon.filter import integrate_events, state_to_image  # noqa: E402

HEIGHT, WIDTH, BINS = 260, 346, 5
EVENTS_PER_FRAME, FRAME_US = 20_000, 33_333
DOC = ROOT / "docs" / "reconstruction.md"
BEGIN, END = "<!-- bench_recon:begin -->", "<!-- bench_recon:end -->"


def frames_per_second(step: Callable[[int], object], steps: int, repeats: int) -> list[float]:
    """Frames/s of ``repeats`` timed runs of ``steps`` calls of ``step(k)`` (after warm-up)."""
    for k in range(3):
        step(k)
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        for k in range(steps):
            step(k)
        rates.append(steps / (time.perf_counter() - start))
    return rates


def net_step(
    name: str, voxels: torch.Tensor, precision: str = "float32"
) -> Callable[[int], object]:
    rec = build(name, pretrained=False, precision=precision)
    rec.reset()
    return lambda k: rec.step(voxels[k % len(voxels)])


def jit_step(name: str, voxels: torch.Tensor) -> Callable[[int], object]:
    """The net traced and frozen, the state passed explicitly."""
    net = build(name, pretrained=False).net.eval()
    warnings.filterwarnings("ignore", category=torch.jit.TracerWarning)
    with torch.no_grad():
        _, state = net(voxels[:1], None)
        traced = torch.jit.optimize_for_inference(
            torch.jit.freeze(torch.jit.trace(net, (voxels[:1], state), check_trace=False))
        )
    holder = {"state": state}

    def step(k: int) -> object:
        with torch.no_grad():
            image, holder["state"] = traced(voxels[k % len(voxels)][None], holder["state"])
        return image

    return step


def conv_macs_per_frame(name: str) -> int:
    """Multiply-adds of the net's convolutions for one 260x346 frame (forward hooks)."""
    net = build(name, pretrained=False).net
    total = 0

    def hook(module: torch.nn.Conv2d, inputs: tuple, output: torch.Tensor) -> None:
        nonlocal total
        k = module.kernel_size[0] * module.kernel_size[1]
        total += output.numel() * (module.in_channels // module.groups) * k

    handles = [
        m.register_forward_hook(hook) for m in net.modules() if isinstance(m, torch.nn.Conv2d)
    ]
    with torch.no_grad():
        net(torch.zeros(1, BINS, HEIGHT, WIDTH), None)
    for handle in handles:
        handle.remove()
    return total


def conv_share(name: str, voxels: torch.Tensor, steps: int = 3) -> float:
    """The fraction of the net's CPU time spent in convolutions (torch.profiler)."""
    from torch.profiler import ProfilerActivity, profile

    step = net_step(name, voxels)
    step(0)
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for k in range(steps):
            step(k)
    events = prof.key_averages()
    total = sum(e.self_cpu_time_total for e in events)
    conv = sum(e.self_cpu_time_total for e in events if "convolution" in e.key)
    return conv / total


def filter_voxel_step(voxels: torch.Tensor) -> Callable[[int], object]:
    rec = build("filter")
    return lambda k: rec.step(voxels[k % len(voxels)], duration_us=FRAME_US)


def filter_events_step(rng: np.random.Generator) -> Callable[[int], object]:
    config = FilterConfig()
    n = EVENTS_PER_FRAME
    x = rng.integers(0, WIDTH, n).astype(np.uint16)
    y = rng.integers(0, HEIGHT, n).astype(np.uint16)
    t = np.sort(rng.integers(0, FRAME_US, n)).astype(np.int64)
    p = rng.choice(np.array([-1, 1], dtype=np.int8), n)
    holder = {"state": np.zeros((HEIGHT, WIDTH))}

    def step(k: int) -> object:
        t0 = k * FRAME_US
        holder["state"] = integrate_events(
            holder["state"],
            x,
            y,
            t + t0,
            p,
            t_state_us=t0,
            t_end_us=t0 + FRAME_US,
            contrast=config.contrast,
            cutoff_rad_s=config.cutoff_rad_s,
        )
        return state_to_image(holder["state"], quantile=0.99, min_range=config.contrast)

    return step


def _goal(frames_per_s: float) -> str:
    return "met" if frames_per_s >= 30 else "not met"


def wait_for_quiet(max_load: float, timeout_s: float) -> None:
    """Poll the 1-minute load average until it falls below ``max_load`` (or time runs out)."""
    deadline = time.monotonic() + timeout_s
    while os.getloadavg()[0] >= max_load and time.monotonic() < deadline:
        time.sleep(10)


def run(threads: int, steps: int, repeats: int, jit: bool) -> list[str]:
    torch.set_num_threads(threads)
    rng = np.random.default_rng(0)
    voxels = torch.from_numpy(rng.standard_normal((4, BINS, HEIGHT, WIDTH)).astype(np.float32))
    cases: list[tuple[str, Callable[[], Callable[[int], object]], int]] = [
        ("firenet", lambda: net_step("firenet", voxels), steps),
        ("firenet bfloat16", lambda: net_step("firenet", voxels, "bfloat16"), steps),
        ("e2vid", lambda: net_step("e2vid", voxels), max(3, steps // 5)),
        ("e2vid bfloat16", lambda: net_step("e2vid", voxels, "bfloat16"), max(3, steps // 5)),
        ("filter (voxel)", lambda: filter_voxel_step(voxels), steps),
        ("filter (events)", lambda: filter_events_step(rng), steps),
    ]
    if jit:
        cases.insert(1, ("firenet+jit", lambda: jit_step("firenet", voxels), steps))
        cases.insert(4, ("e2vid+jit", lambda: jit_step("e2vid", voxels), max(3, steps // 5)))
    load_before = os.getloadavg()[0]
    lines = [
        f"{HEIGHT}x{WIDTH}, {BINS} bins, {threads} CPU threads, torch {torch.__version__}, "
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
        "",
        "| reconstructor | frames/s (median) | frames/s (best) | ms/frame (median) |",
        "|---|---:|---:|---:|",
    ]
    medians = {}
    with torch.inference_mode():
        for name, make, n in cases:
            rates = frames_per_second(make(), n, repeats)
            median = statistics.median(rates)
            medians[name] = median
            lines.append(f"| {name} | {median:.1f} | {max(rates):.1f} | {1000 / median:.1f} |")
            print(lines[-1], flush=True)
    macs = {name: conv_macs_per_frame(name) for name in ("firenet", "e2vid")}
    share = conv_share("firenet", voxels)
    lines += [
        "",
        f"Convolution multiply-adds per frame: FireNet {macs['firenet'] / 1e9:.2f} G, "
        f"E2VID {macs['e2vid'] / 1e9:.1f} G. FireNet spends {100 * share:.0f}% of its CPU time "
        "in convolutions (torch.profiler), the rest in element-wise gate arithmetic and "
        "concatenations.",
        f"FireNet / E2VID speed ratio: {medians['firenet'] / medians['e2vid']:.1f}x; "
        f"Goal FireNet >= 30 frames/s: {_goal(medians['firenet'])} in float32, "
        f"{_goal(medians['firenet bfloat16'])} in bfloat16 "
        f"({medians['firenet bfloat16'] / medians['firenet']:.1f}x float32; "
        f"CPU bfloat16 support: {cpu_bfloat16_units()}).",
        f"Load average (1 min) {load_before:.1f} before, {os.getloadavg()[0]:.1f} after "
        f"(a shared machine: other jobs compete for the cores).",
    ]
    return lines


def write_docs(lines: list[str], command: str) -> None:
    text = DOC.read_text(encoding="utf-8")
    if BEGIN not in text or END not in text:
        raise SystemExit(f"{DOC} lacks the markers {BEGIN} ... {END}")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    block = "\n".join([BEGIN, "", f"`{command}`", "", *lines, "", END])
    write_text_atomic(DOC, head + block + tail)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--steps", type=int, default=20, help="frames per timed run")
    parser.add_argument("--repeats", type=int, default=5, help="timed runs per reconstructor")
    parser.add_argument("--no-jit", action="store_true", help="skip the traced-net rows")
    parser.add_argument(
        "--wait-quiet",
        type=float,
        default=0.0,
        metavar="SECONDS",
        help="first wait up to this long for the 1-minute load average to drop below --max-load",
    )
    parser.add_argument("--max-load", type=float, default=1.0)
    parser.add_argument("--write-docs", action="store_true", help=f"update {DOC.name}")
    args = parser.parse_args()
    if args.wait_quiet > 0:
        wait_for_quiet(args.max_load, args.wait_quiet)
    lines = run(args.threads, args.steps, args.repeats, jit=not args.no_jit)
    print("\n".join(lines))
    if args.write_docs:
        argv = " ".join(a for a in sys.argv[1:] if a != "--write-docs")
        write_docs(lines, f"uv run python benchmarks/bench_recon.py {argv}".strip())


if __name__ == "__main__":
    main()

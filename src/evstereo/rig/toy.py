"""A tiny scene and an ideal event pixel model, for the rig module's tests, results and docs.

Not a simulator for training data (that is :mod:`evstereo.sim`): no noise, no refractory
period, no bandwidth limit. It gives frames and events with a *known* clock offset and a *known*
contrast threshold, which is what :mod:`evstereo.rig.sync` and :mod:`evstereo.rig.threshold`
are checked against.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from evstereo.events import Events


@dataclass(frozen=True, eq=False)
class ToyScene:
    """A sinusoidal texture that drifts irregularly while its brightness flickers irregularly.

    ``intensity(t_us)`` is ``(H, W)`` float64 in about [0.05, 1]; motion and brightness are sums
    of a few sinusoids with random frequencies (log-uniform in 0.5 Hz to ``max_hz``), so the activity varies irregularly.
    """

    height: int
    width: int
    seed: int = 0
    motion_px: float = 6.0
    flicker: float = 0.25
    max_hz: float = 25.0

    def _params(self) -> dict[str, np.ndarray]:
        rng = np.random.default_rng(self.seed)
        return {
            "k": rng.uniform(0.15, 0.8, (6, 2)) * rng.choice([-1, 1], (6, 2)),
            "phase": rng.uniform(0, 2 * np.pi, 6),
            "amp": rng.uniform(0.5, 1.0, 6),
            "f": np.exp(rng.uniform(np.log(0.5), np.log(self.max_hz), (3, 6))),
            "phi": rng.uniform(0, 2 * np.pi, (3, 6)),
        }

    def intensity(self, t_us: float) -> np.ndarray:
        """``(H, W)`` float64 intensity at time ``t_us`` (µs)."""
        p = self._params()
        t = float(t_us) * 1e-6
        wave = np.sin(2 * np.pi * p["f"] * t + p["phi"]).sum(axis=1) / np.sqrt(
            p["f"].shape[1]
        )  # (3,)
        dx, dy, g = self.motion_px * wave[0], self.motion_px * wave[1], self.flicker * wave[2]
        ys, xs = np.mgrid[0 : self.height, 0 : self.width].astype(np.float64)
        arg = p["k"][:, 0, None, None] * (xs - dx) + p["k"][:, 1, None, None] * (ys - dy)
        tex = (p["amp"][:, None, None] * np.sin(arg + p["phase"][:, None, None])).sum(0)
        tex = 0.5 + 0.5 * tex / p["amp"].sum()
        return (0.08 + 0.72 * tex) * np.exp(g)


def simulate_events(
    scene: ToyScene,
    t_us: np.ndarray,
    *,
    threshold_on: float = 0.2,
    threshold_off: float = 0.2,
    eps: float = 1e-3,
) -> Events:
    """Ideal events of ``scene`` sampled at times ``t_us`` ``(S,)`` (µs, increasing).

    Each pixel keeps a reference log level ``log(I + eps)``; every crossing of ``ref ± C`` gives
    one event, its time interpolated linearly between the two samples (as ESIM does).
    """
    t = np.asarray(t_us, dtype=np.float64)
    previous = np.log(scene.intensity(t[0]) + eps).ravel()
    ref = previous.copy()
    xs, ys, ts, ps = [], [], [], []
    for k in range(1, len(t)):
        current = np.log(scene.intensity(t[k]) + eps).ravel()
        up = np.floor((current - ref) / threshold_on).clip(min=0).astype(np.int64)
        down = np.floor((ref - current) / threshold_off).clip(min=0).astype(np.int64)
        for count, sign, c in ((up, 1, threshold_on), (down, -1, threshold_off)):
            pix = np.repeat(np.arange(count.size), count)
            if pix.size == 0:
                continue
            start = np.cumsum(count) - count
            level = np.arange(pix.size) - np.repeat(start, count) + 1  # 1..n per pixel
            crossing = ref[pix] + sign * level * c
            slope = current[pix] - previous[pix]
            frac = np.clip((crossing - previous[pix]) / np.where(slope == 0, 1, slope), 0, 1)
            ts.append(t[k - 1] + frac * (t[k] - t[k - 1]))
            xs.append(pix % scene.width)
            ys.append(pix // scene.width)
            ps.append(np.full(pix.size, sign, dtype=np.int8))
        ref += up * threshold_on - down * threshold_off
        previous = current
    if not ts:
        return Events.empty(scene.height, scene.width)
    t_all = np.rint(np.concatenate(ts)).astype(np.int64)
    order = np.argsort(t_all, kind="stable")
    return Events(
        x=np.concatenate(xs)[order],
        y=np.concatenate(ys)[order],
        t=t_all[order],
        p=np.concatenate(ps)[order],
        height=scene.height,
        width=scene.width,
    )

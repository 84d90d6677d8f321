"""Who surveys which peak: a consensus-based bundle auction (CBBA-style, Choi, Brunet & How
2009), decided by every member from what it hears, with no central node. Pure: numpy in/out.

Tasks are the map's peaks (``planner.peaks.local_maxima``), numbered the same way by every
member holding the same map version. A task's worth is the fleet's residual mass (the map where
no sensor of the fleet has looked yet) on a disc of ``claim_radius`` around its peak, sampled;
it is *done* when less than ``done_fraction`` of its mass is left.

Each member keeps a *bundle*: up to ``bundle_size`` tasks in the order it will fly them, each
with the bid it made when adding it (frozen: ``worth / (path distance + T)``, the path from its
position through the tasks before it; ``T`` the transit horizon). It publishes its bundle; from
the latest bundles of the live members it

1. *releases* (CBBA's bundle release) the first task of its bundle that another member bids
   higher for (ties: the lower id wins), and every task after it (their bids assumed it), and
   any done task;
2. *builds*: appends, while the bundle has room, the free task (not done, not held, and where
   its bid beats every other member's) with the best bid from the end of its path.

The winner of a task is the highest bidder among the latest bundles; members agree once their
messages are through (a few publish periods). A member lost (no message for the loss timeout)
is simply absent from ``others``: its tasks are free and are taken at the next build; a joined
member's bundle counts from its first message. A partition is two smaller fleets; when it heals,
step 1 settles each double claim.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["BundleAuction", "disc_samples", "task_worth"]


def disc_samples(points: np.ndarray, radius: float, rings: int = 3, per_ring: int = 8) -> np.ndarray:
    """Sample points (n, k, 2) on a disc of ``radius`` around each of ``points`` (n, 2): the
    centre and ``rings`` rings of ``per_ring`` points."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    r = radius * np.arange(1, rings + 1) / rings
    a = np.linspace(0.0, 2.0 * math.pi, per_ring, endpoint=False)
    off = np.concatenate([[[0.0, 0.0]], (r[:, None, None] * np.stack([np.cos(a), np.sin(a)], -1)).reshape(-1, 2)])
    return pts[:, None, :] + off[None, :, :]


def task_worth(base_values: np.ndarray, coverage: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """From ``base_values`` and ``coverage`` (n, k) at each task's disc samples: the residual
    worth (n,) (mean of ``h (1 - c)``) and the left fraction (n,) of its mass."""
    h = np.asarray(base_values, dtype=float)
    left = h * (1.0 - np.clip(np.asarray(coverage, dtype=float), 0.0, 1.0))
    total = h.sum(axis=1)
    worth = left.mean(axis=1)
    frac = np.where(total > 0, left.sum(axis=1) / np.where(total > 0, total, 1.0), 0.0)
    return worth, frac


class BundleAuction:
    """One member's side of the auction (module docstring) over ``points`` (n, 2)."""

    def __init__(self, vehicle_id: int, points, *, bundle_size: int = 3, transit_horizon_m: float = 5.0,
                 done_fraction: float = 0.25) -> None:
        self.vehicle_id = int(vehicle_id)
        self.points = np.asarray(points, dtype=float).reshape(-1, 2)
        self.bundle_size = int(bundle_size)
        self.horizon = float(transit_horizon_m)
        self.done_fraction = float(done_fraction)
        self.bundle: list[tuple[int, float]] = []
        self.done = np.zeros(len(self.points), dtype=bool)
        self.given_up: set[int] = set()  # tasks this member tried and will not bid for again

    def claims(self) -> tuple[tuple[int, float], ...]:
        return tuple(self.bundle)

    def _beats(self, bid: float, vid: int, other_bid: float, other_vid: int) -> bool:
        return bid > other_bid or (bid == other_bid and vid < other_vid)

    def best_other(self, others: dict[int, tuple[tuple[int, float], ...]]) -> dict[int, tuple[float, int]]:
        """Per task, the best (bid, vehicle) among the other members' bundles."""
        best: dict[int, tuple[float, int]] = {}
        for vid, bundle in others.items():
            if vid == self.vehicle_id:
                continue
            for task, bid in bundle:
                if 0 <= task < len(self.points):
                    cur = best.get(task)
                    if cur is None or self._beats(bid, vid, cur[0], cur[1]):
                        best[task] = (float(bid), int(vid))
        return best

    def winners(self, others) -> dict[int, int]:
        """Per claimed task, the winning member (this one included)."""
        best = self.best_other(others)
        out = {t: v for t, (_, v) in best.items()}
        for task, bid in self.bundle:
            cur = best.get(task)
            if cur is None or self._beats(bid, self.vehicle_id, cur[0], cur[1]):
                out[task] = self.vehicle_id
        return out

    def update(self, here_xy, worth, left_fraction, others) -> bool:
        """One round: release, then build (module docstring). ``worth`` and ``left_fraction``
        (n,) from ``task_worth``; ``others``: vehicle id -> its latest bundle. True if the
        bundle changed."""
        worth = np.asarray(worth, dtype=float)
        self.done |= np.asarray(left_fraction, dtype=float) < self.done_fraction
        before = list(self.bundle)
        best = self.best_other(others)
        for k, (task, bid) in enumerate(self.bundle):
            cur = best.get(task)
            lost = cur is not None and not self._beats(bid, self.vehicle_id, cur[0], cur[1])
            if lost or self.done[task] or task in self.given_up:
                del self.bundle[k:]
                break
        end = np.asarray(here_xy, dtype=float).reshape(2)
        dist_so_far = 0.0
        for task, _ in self.bundle:
            dist_so_far += math.hypot(*(self.points[task] - end))
            end = self.points[task]
        while len(self.bundle) < self.bundle_size:
            held = {t for t, _ in self.bundle}
            d = np.hypot(*(self.points - end).T)
            bids = worth / (dist_so_far + d + self.horizon)
            order = np.argsort(-bids, kind="stable")
            pick = None
            for j in order:
                j = int(j)
                if self.done[j] or j in held or j in self.given_up or not bids[j] > 0:
                    continue
                cur = best.get(j)
                if cur is None or self._beats(float(bids[j]), self.vehicle_id, cur[0], cur[1]):
                    pick = j
                    break
            if pick is None:
                break
            self.bundle.append((pick, float(bids[pick])))
            dist_so_far += float(d[pick])
            end = self.points[pick]
        return self.bundle != before

    def give_up(self, task: int) -> None:
        """This member will not bid for ``task`` again (it flew there and found nothing to do)."""
        self.given_up.add(int(task))
        self.bundle = self.bundle[: [t for t, _ in self.bundle].index(task)] if task in [t for t, _ in self.bundle] else self.bundle

    def target(self) -> int | None:
        """The task this member flies to now: the first of its bundle."""
        return self.bundle[0][0] if self.bundle else None

"""The random world of ``companion bench world``: one seeded draw per flight.

``draw_flight(seed, k)`` is flight ``k`` of campaign ``seed`` (its own generator,
``default_rng([seed, k])``, so ``--seed S --only K`` reproduces it alone): an airframe (a
shipped one, or a random one within PX4's range written as a ``sitl-stub --vehicle`` file), a
map (1-50 Gaussians of random widths and weights, the same discretized on a random grid, a
peak on the edge, a nearly flat map), a start (inside, on the edge, a little outside), a
config (disc / down camera / forward camera with ``yaw_mode: path`` / range sensor, altitude
per peak on or off, speed and altitude), an update schedule (none, random times, a burst, the
simulated estimator), wind and gusts (the stub's ``--wind`` / ``--gusts``) and a CPU hog
beside the flight. A few draws are invalid input on purpose (``Draw.invalid`` says which):
the companion must refuse them with exit 2 and one line.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from companion.maps import GaussianMixture
from sitl_stub.airframes import airframe_names

__all__ = ["Draw", "draw_flight", "random_airframe", "random_map", "mixture_yaml", "updated_map"]

G = 9.80665
SENSORS = ("disc", "down", "forward", "range")
INVALID = ("nan_cell", "negative_weight", "config_typo", "speed_zero")  # and "start_outside"


@dataclass
class Draw:
    """Everything one flight of the world is made of (plain data; ``write`` makes the files)."""

    seed: int
    k: int
    airframe: str | dict          # a shipped name, or the sections of a random airframe file
    umap: GaussianMixture         # the map (a grid map is this mixture discretized)
    map_kind: str                 # mixture | grid | edge | flat
    grid_res: float               # > 0: written as a .npz grid of this cell size
    start: tuple[float, float]
    config: dict                  # the companion YAML
    sensor: str
    per_peak: bool
    updates: str                  # none | random | burst | estimator
    update_times: list = field(default_factory=list)  # vehicle seconds into the survey
    update_kinds: list = field(default_factory=list)  # move | small, one per time
    wind: tuple | None = None     # steady N, E m/s
    gusts: float = 0.0            # sigma m/s
    load: bool = False            # a CPU hog beside the flight
    invalid: str | None = None    # the kind of bad input (None: a valid draw)

    @property
    def duration_s(self) -> float:
        return float(self.config["mission"]["duration_s"])

    @property
    def ceiling_m(self) -> float:
        """The highest altitude the draw asks for (climbs are judged above it)."""
        s = self.config.get("sensor", {})
        alt = float(s.get("altitude_m") or self.config["mission"]["altitude_m"])
        return max(alt, float(s["max_altitude_m"])) if s.get("altitude_per_peak") else alt

    def label(self) -> str:
        frame = self.airframe if isinstance(self.airframe, str) else (
            f"rnd h{self.airframe['hover']:.2f} m{self.airframe['vehicle']['mass_kg']:.2f}")
        wind = "-" if self.wind is None else f"{math.hypot(*self.wind):.1f}" + (f"+g{self.gusts:.2f}" if self.gusts else "")
        where = f"{self.map_kind}/{len(self.umap.weights)}" + (f"@{self.grid_res:g}" if self.grid_res > 0 else "")
        return (f"{frame:<16} {where:<14} {self.sensor + ('/pp' if self.per_peak else ''):<10} "
                f"{self.updates:<9} {wind:<9} {'hog' if self.load else '-':<4}{self.invalid or ''}")

    def write(self, folder: Path) -> tuple[list[str], list[str]]:
        """The map, config and airframe files in ``folder``; (companion args, stub args)."""
        folder.mkdir(parents=True, exist_ok=True)
        map_path = folder / ("watched.npz" if self.grid_res > 0 else "watched.yaml")
        map_path.write_bytes(map_bytes(self.umap, self.grid_res, nan_cell=self.invalid == "nan_cell",
                                       negative=self.invalid == "negative_weight"))
        (folder / "config.yaml").write_text(yaml.safe_dump(self.config, sort_keys=False))
        comp = ["--map", str(map_path), "--start", f"{self.start[0]!r},{self.start[1]!r}",
                "--config", str(folder / "config.yaml")]
        if self.updates == "estimator":
            comp.append("--estimator")
        if isinstance(self.airframe, str):
            stub = ["--airframe", self.airframe]
        else:
            frame = {"name": "random", "description": "drawn by companion bench world",
                     "vehicle": self.airframe["vehicle"], "control": self.airframe["control"]}
            (folder / "airframe.yaml").write_text(yaml.safe_dump(frame, sort_keys=False))
            stub = ["--vehicle", str(folder / "airframe.yaml")]
        if self.wind is not None:
            stub.append(f"--wind={self.wind[0]:.3f},{self.wind[1]:.3f}")
        if self.gusts > 0:
            stub.append(f"--gusts={self.gusts:.3f}")
        return comp, stub


def random_airframe(rng: np.random.Generator) -> dict:
    """A tuned quadrotor within PX4's range: hover thrust 0.10-0.75, mass 0.3-3.5 kg, rotor
    time constant 0.02-0.10 s, linear drag 0.25-1 N/(m/s) per kg, rate gains scaled to the
    frame's torque authority (2.83 T_max arm / I, as the shipped frames) for a rate-loop
    bandwidth k of 0.8-1.5 / rotor time constant within 15-100 rad/s (the shipped frames: k tau
    0.85-2.0, k 17 (sih_quadx) to 100 (racer_5in)). A draw whose stub roll step of 20 deg
    overshoots by more than 25 % or does not settle within 1 s is drawn again (``tuned``): an
    untuned frame limit-cycles its motors whatever flies it (seed 1's first campaign had three)."""
    for _ in range(30):
        frame = _airframe_once(rng)
        if tuned(frame):
            return frame
    raise RuntimeError("random_airframe: no tuned frame in 30 draws")


def tuned(frame: dict) -> bool:
    """True when the stub's attitude loop on ``frame`` answers a 20 deg roll step with at
    most 25 % overshoot, settled within 1 s (``sitl_stub.bench.roll_step_response``)."""
    from sitl_stub.bench import roll_step_response
    from sitl_stub.config import load_sim_config

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "frame.yaml"
        path.write_text(yaml.safe_dump({"vehicle": frame["vehicle"], "control": frame["control"]}))
        step = roll_step_response(load_sim_config(vehicle=str(path)), step_deg=20.0)
    return step["overshoot_pct"] <= 25.0 and step["settling_time_s"] <= 1.0


def _airframe_once(rng: np.random.Generator) -> dict:
    mass = float(np.exp(rng.uniform(np.log(0.3), np.log(3.5))))
    hover = float(rng.uniform(0.10, 0.75))
    arm = float(np.clip(0.15 * mass ** (1 / 3) * rng.uniform(0.8, 1.25), 0.05, 0.35))
    ixx = float(rng.uniform(0.3, 0.6) * mass * arm ** 2)
    izz = 1.7 * ixx
    t_max = mass * G / (4.0 * hover)
    q_max = float(rng.uniform(0.013, 0.018) * t_max)
    tau = float(rng.uniform(0.02, 0.10))
    k = float(np.clip(rng.uniform(0.8, 1.5) / tau, 15.0, 100.0))
    rp = float(np.clip(k * ixx / (2.83 * t_max * arm), 0.01, 0.5))
    ry = float(np.clip(0.157 * k * izz / (4.0 * q_max), 0.01, 0.6))
    control = {"roll_p": round(0.3 * k * rng.uniform(0.9, 1.1), 3), "pitch_p": 0.0,
               "roll_rate_max_deg": float(np.clip(11.0 * k * rng.uniform(1.0, 1.5), 150.0, 1000.0)),
               "rate_p": [rp, rp, ry], "rate_i": [1.333 * rp, 1.333 * rp, 0.5 * ry],
               "rate_d": [min(0.02 * rp, 0.01), min(0.02 * rp, 0.01), 0.0]}
    control["pitch_p"] = control["roll_p"]
    control["pitch_rate_max_deg"] = control["roll_rate_max_deg"]
    if hover < 0.2:
        control["thrust_min"] = max(0.05, round(0.5 * hover, 3))  # MPC_THR_MIN below the hover
    vehicle = {"mass_kg": round(mass, 4), "inertia_kgm2": [ixx, ixx, izz], "max_thrust_n": round(t_max, 4),
               "max_torque_nm": q_max, "arm_roll_m": arm, "arm_pitch_m": arm,
               "motor_tau_s": round(tau, 4),
               "drag_linear": round(mass * float(rng.uniform(0.25, 1.0)), 4),
               "drag_angular": ixx * float(rng.uniform(0.8, 1.2))}
    return {"hover": mass * G / (4.0 * vehicle["max_thrust_n"]), "vehicle": vehicle, "control": control}


def random_map(rng: np.random.Generator) -> tuple[GaussianMixture, str, float]:
    """(mixture, kind, grid cell size or 0): random bounds 12-40 m a side holding the home
    (0, 0) or leaving it up to 4 m outside; 1-50 Gaussians of widths 0.3-6 m and random
    weights, a peak on the edge, or a nearly flat map; a third of them as a grid."""
    half = rng.uniform(6.0, 20.0, size=2)
    off = rng.uniform(-half + 0.5, half - 0.5) if rng.random() < 0.9 else np.sign(rng.uniform(-1, 1, 2)) * (half + rng.uniform(0, 4, 2))
    b = (float(-half[0] - off[0]), float(half[0] - off[0]), float(-half[1] - off[1]), float(half[1] - off[1]))
    lo, hi = np.array([b[0], b[2]]), np.array([b[1], b[3]])
    kind = rng.choice(["mixture", "edge", "flat"], p=[0.7, 0.15, 0.15])
    if kind == "mixture":
        n = int(rng.integers(1, 51))
        means = rng.uniform(lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo), size=(n, 2))
        stds = rng.uniform(0.3, 6.0, size=(n, 2))
        weights = rng.exponential(1.0, n) + 1e-3
    elif kind == "edge":
        n = int(rng.integers(1, 4))
        means = rng.uniform(lo, hi, size=(n, 2))
        axis = int(rng.integers(0, 2))
        means[0, axis] = (lo if rng.random() < 0.5 else hi)[axis] + rng.uniform(-1.0, 0.3)
        stds = rng.uniform(0.5, 4.0, size=(n, 2))
        weights = np.r_[3.0, rng.uniform(0.1, 1.0, n - 1)]
    else:
        n = int(rng.integers(1, 4))
        means = rng.uniform(lo, hi, size=(n, 2))
        stds = np.full((n, 2), 4.0 * float(max(hi - lo))) * rng.uniform(1.0, 2.0, size=(n, 2))
        weights = rng.uniform(0.5, 1.0, n)
    gm = GaussianMixture.from_std(weights / weights.sum(), means, stds, bounds=b)
    res = float(rng.choice([0.1, 0.2, 0.25, 0.5, 1.0])) if rng.random() < 0.35 else 0.0
    return gm, str(kind), res


def updated_map(current: GaussianMixture, kind: str, rng: np.random.Generator) -> GaussianMixture:
    """The next map of an update: ``move`` draws new means (same widths and weights),
    ``small`` nudges the means by ~0.3 m and the weights by +-10 %."""
    b = current.bounds
    lo, hi = np.array([b[0], b[2]]), np.array([b[1], b[3]])
    if kind == "move":
        means = rng.uniform(lo, hi, size=current.means.shape)
        weights = current.weights
    else:
        means = np.clip(current.means + rng.normal(0.0, 0.3, size=current.means.shape), lo - 1.0, hi + 1.0)
        weights = current.weights * rng.uniform(0.9, 1.1, size=current.weights.shape)
    return GaussianMixture(weights / weights.sum(), means, current.covariances, bounds=b)


def mixture_yaml(gm: GaussianMixture, negative: bool = False) -> bytes:
    """DESIGN.md's map format for ``gm`` (``negative``: the first weight made negative)."""
    lines = ["type: gaussian_mixture", f"bounds: [{', '.join(repr(float(v)) for v in gm.bounds)}]", "components:"]
    for i, (w, mu, cov) in enumerate(zip(gm.weights, gm.means, gm.covariances)):
        w = -float(w) if negative and i == 0 else float(w)
        lines.append(f"  - {{weight: {w!r}, mean: [{float(mu[0])!r}, {float(mu[1])!r}], "
                     f"cov: [[{float(cov[0, 0])!r}, {float(cov[0, 1])!r}], [{float(cov[1, 0])!r}, {float(cov[1, 1])!r}]]}}")
    return ("\n".join(lines) + "\n").encode()


def map_bytes(gm: GaussianMixture, res: float, nan_cell: bool = False, negative: bool = False) -> bytes:
    """The map file's bytes: a YAML mixture, or (``res`` > 0) a ``.npz`` grid (values, bounds)."""
    if res <= 0:
        return mixture_yaml(gm, negative)
    import io

    grid = gm.discretize(res)
    values = np.array(grid.values, dtype=float)
    if nan_cell:
        values[values.shape[0] // 2, values.shape[1] // 2] = np.nan
    if negative:
        values[0, 0] = -1.0
    buf = io.BytesIO()
    np.savez(buf, values=values, bounds=np.array(grid.bounds, dtype=float))
    return buf.getvalue()


def _start(gm: GaussianMixture, rng: np.random.Generator) -> tuple[float, float]:
    b = gm.bounds
    lo, hi = np.array([b[0], b[2]]), np.array([b[1], b[3]])
    u = rng.random()
    if u < 0.65:
        p = rng.uniform(lo + 0.5, hi - 0.5)
    elif u < 0.95:  # on an edge or in a corner
        p = rng.uniform(lo, hi)
        axis = int(rng.integers(0, 2))
        p[axis] = (lo if rng.random() < 0.5 else hi)[axis]
    else:  # a little outside the map: refused (companion run checks --start against the bounds)
        p = rng.uniform(lo, hi)
        axis = int(rng.integers(0, 2))
        p[axis] = lo[axis] - rng.uniform(0.5, 3.0) if rng.random() < 0.5 else hi[axis] + rng.uniform(0.5, 3.0)
    return float(p[0]), float(p[1])


def _config(rng: np.random.Generator, sensor: str, per_peak: bool) -> dict:
    altitude = round(float(rng.uniform(0.8, 2.5)), 2)
    cfg = {"mission": {"altitude_m": altitude, "duration_s": round(float(rng.uniform(15.0, 40.0)), 1)},
           "follower": {"v_des": round(float(rng.uniform(0.3, 1.2)), 2)}}
    if sensor == "disc":
        cfg["planner"] = {"sensor_radius_m": round(float(rng.uniform(0.5, 2.0)), 2)}
        return cfg
    if sensor == "range":
        cfg["mission"]["altitude_m"] = round(float(rng.uniform(0.8, 1.8)), 2)
        cfg["sensor"] = {"model": "range", "range_radius_m": round(float(rng.uniform(0.3, 1.0)), 2),
                         "range_max_altitude_m": 2.0, "p_max": 0.9, "max_useful_speed": 1.5}
        return cfg
    s = {"model": "camera", "hfov_deg": 60, "vfov_deg": 45, "gimballed": False, "half_range_m": 3.0,
         "incidence_exponent": 1.0, "max_useful_speed": 2.0, "altitude_m": altitude}
    if sensor == "forward":
        s.update({"mount_pitch_deg": 30, "max_range_m": 50, "yaw_mode": "path", "yaw_rate_deg_s": 30,
                  "yaw_accel_deg_s2": 30, "yaw_lead_s": 0.40, "yaw_lead_accel_s2": 0.08})
    if per_peak:
        lo = round(float(rng.uniform(0.8, 1.2)), 2)
        s.update({"altitude_per_peak": True, "min_altitude_m": lo,
                  "max_altitude_m": round(float(rng.uniform(max(lo + 0.5, altitude), 3.5)), 2),
                  "altitude_slope": 0.25})
    cfg["sensor"] = s
    return cfg


def draw_flight(seed: int, k: int) -> Draw:
    """Flight ``k`` of campaign ``seed`` (reproducible alone: its own generator)."""
    rng = np.random.default_rng([seed, k])
    frames = airframe_names()
    airframe = str(rng.choice(frames)) if rng.random() < 0.4 else random_airframe(rng)
    gm, kind, res = random_map(rng)
    if res > 0:  # the grid's own bounds (a whole number of cells), where the start is checked
        gm = GaussianMixture(gm.weights, gm.means, gm.covariances, bounds=gm.discretize(res).bounds)
    start = _start(gm, rng)
    b = gm.bounds
    outside = not (b[0] <= start[0] <= b[1] and b[2] <= start[1] <= b[3])
    sensor = str(rng.choice(SENSORS))
    per_peak = sensor in ("down", "forward") and rng.random() < 0.5
    config = _config(rng, sensor, per_peak)
    duration = config["mission"]["duration_s"]
    updates = str(rng.choice(["none", "random", "burst", "estimator"], p=[0.35, 0.3, 0.2, 0.15]))
    times: list[float] = []
    if updates == "random":
        times = sorted(float(t) for t in rng.uniform(1.0, duration - 1.0, size=int(rng.integers(1, 6))))
    elif updates == "burst":
        t0 = float(rng.uniform(1.0, duration - 3.0))
        times = sorted(float(t) for t in t0 + rng.uniform(0.0, 1.5, size=int(rng.integers(3, 9))))
    kinds = [str(rng.choice(["move", "small"])) for _ in times]
    u = rng.random()
    wind = None if u < 0.5 else tuple(float(v) for v in rng.uniform(0.3, 2.0) * _unit(rng))
    gusts = round(float(rng.uniform(0.05, 0.4)), 3) if u >= 0.75 else 0.0
    load = bool(rng.random() < 0.2)
    invalid = str(rng.choice(INVALID)) if rng.random() < 0.06 else ("start_outside" if outside else None)
    if invalid == "config_typo":
        config["follower"]["v_dess"] = config["follower"].pop("v_des")
    elif invalid == "speed_zero":
        config["follower"]["v_des"] = 0.0
    elif invalid == "nan_cell" and res <= 0:
        res = 0.5  # a NaN cell needs a grid (the start is then checked against the grid's bounds)
    return Draw(seed, k, airframe, gm, kind, res, start, config, sensor, per_peak, updates, times, kinds,
                wind, gusts, load, invalid)


def _unit(rng: np.random.Generator) -> np.ndarray:
    a = rng.uniform(0.0, 2.0 * math.pi)
    return np.array([math.cos(a), math.sin(a)])

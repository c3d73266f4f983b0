"""One simulation run: world -> tour -> sensor frames + odometry -> files in an output directory.

Outputs: the CARMEN log (ROBOTLASER1 + ODOM), gt_traj.txt (`stamp x y theta` per scan),
gt_walls.pgm/.yaml (walls only), world_full.pgm/.yaml (what the sensor saw), meta.json.
The same configuration and seed give the same bytes in every file.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from ..errors import InputError
from . import carmen, floorplan, odometry, planner
from .raycast import RayCaster
from .sensors import Itof, ItofParams, Lidar, LidarParams
from .worlds import OccupancyGrid, load_map, save_map

SENSORS = ("lidar", "itof")
START_STAMP_S = 1000.0
FORMAT = "rangeslam-sim/1"


@dataclass
class SimConfig:
    world: str
    sensor: str = "lidar"
    seed: int = 0
    duration_s: float | None = None
    furniture: bool = False
    lidar: LidarParams = field(default_factory=LidarParams)
    itof: ItofParams = field(default_factory=ItofParams)
    odometry: odometry.OdometryParams = field(default_factory=odometry.OdometryParams)
    planner: planner.PlannerParams = field(default_factory=planner.PlannerParams)
    # How the log writes what the sensor model produced, as other loggers do: "no return" as 0,
    # as maximum_range or as maximum_range + 1; amplitudes times a scale (real-valued when not 1).
    log_no_return: str = "zero"
    log_amplitude_scale: float = 1.0


NO_RETURN_CODES = ("zero", "max", "max+1")


@dataclass
class World:
    walls: OccupancyGrid
    full: OccupancyGrid
    waypoints: np.ndarray | None
    info: dict[str, Any]


@dataclass
class SimResult:
    log_path: Path
    out_dir: Path
    meta: dict[str, Any]
    trajectory: planner.Trajectory
    odometry: odometry.Odometry
    stamps: np.ndarray
    scans: Any


def apply_overrides(cfg: SimConfig, items: list[str]) -> None:
    """`section.name=value` assignments (sections: lidar, itof, odometry, planner)."""
    for item in items:
        key, sep, value = item.partition("=")
        section, dot, name = key.strip().partition(".")
        if not sep or not dot:
            raise InputError(f"--param expects SECTION.NAME=VALUE, got '{item}'")
        target = getattr(cfg, section, None)
        if section not in ("lidar", "itof", "odometry", "planner") or target is None:
            raise InputError(f"--param: unknown section '{section}' (lidar, itof, odometry, planner)")
        fields = {f.name: f for f in dataclasses.fields(target)}
        if name not in fields:
            raise InputError(f"--param: {section} has no parameter '{name}' "
                             f"(one of {', '.join(sorted(fields))})")
        current = getattr(target, name)
        try:
            if isinstance(current, bool):
                if value.lower() not in ("1", "0", "true", "false", "yes", "no"):
                    raise ValueError(value)
                parsed: Any = value.lower() in ("1", "true", "yes")
            elif isinstance(current, int):
                parsed = int(value)
            else:
                parsed = float(value)
        except ValueError as exc:
            raise InputError(f"--param {key}: bad value '{value}' for a {type(current).__name__}") from exc
        setattr(target, name, parsed)


def resolve_world(spec: str, seed: int, furniture: bool) -> World:
    """A map_server YAML path, or procedural:apartment|office[:SEED[:AREA_M2]] (SEED defaults to the
    run seed; AREA_M2, offices only, builds the floor to that footprint)."""
    if spec.startswith("procedural:"):
        parts = spec.split(":")
        if len(parts) not in (2, 3, 4):
            raise InputError(f"bad procedural world '{spec}' (procedural:apartment|office[:SEED[:AREA_M2]])")
        kind = parts[1]
        try:
            wseed = int(parts[2]) if len(parts) >= 3 else seed
        except ValueError as exc:
            raise InputError(f"bad procedural world seed in '{spec}'") from exc
        try:
            area = float(parts[3]) if len(parts) == 4 else None
        except ValueError as exc:
            raise InputError(f"bad procedural floor area in '{spec}'") from exc
        plan = floorplan.generate(kind, wseed, furniture=furniture, area_m2=area)
        info = {"kind": kind, "world_seed": wseed, "floor_area_m2": round(plan.floor_area_m2, 3),
                "rooms": len(plan.rooms), "doors": len(plan.doors), "furniture_items": plan.furniture_count}
        return World(plan.walls, plan.full, plan.waypoints, info)
    path = Path(spec)
    if path.suffix not in (".yaml", ".yml"):
        raise InputError(f"--world must be a map_server .yaml file or procedural:apartment|office[:SEED], "
                         f"got '{spec}'")
    walls = load_map(path)
    full, count = walls, 0
    if furniture:
        full, count = floorplan.scatter_furniture(walls, seed)
    return World(walls, full, None, {"kind": "map_server", "path": spec, "furniture_items": count})


def resolve_output(out: str) -> tuple[Path, Path]:
    """(directory, log path): OUT is a directory, or a log file name ending in .carmen, .log or .gz."""
    p = Path(out)
    if p.suffix in (".carmen", ".log", ".gz"):
        return p.parent if str(p.parent) else Path("."), p
    return p, p / "log.carmen"


def run(cfg: SimConfig, out: str, *, progress: bool = True) -> SimResult:
    if cfg.sensor not in SENSORS:
        raise InputError(f"unknown sensor '{cfg.sensor}' (choose from {', '.join(SENSORS)})")
    if cfg.duration_s is not None and not cfg.duration_s > 0:
        raise InputError(f"--duration must be positive, got {cfg.duration_s}")
    sp = cfg.planner
    if not 0.05 <= sp.cruise_speed_mps <= 2.0:
        raise InputError(f"planner.cruise_speed_mps must be 0.05-2 m/s, got {sp.cruise_speed_mps}")
    out_dir, log_path = resolve_output(out)
    world = resolve_world(cfg.world, cfg.seed, cfg.furniture)

    path, tour = planner.plan_tour(world.full, sp, world.waypoints)
    traj = planner.drive(path, sp, cfg.duration_s, tour)
    odo = odometry.simulate(traj.t, traj.pose, traj.v, traj.w, cfg.odometry, _rng(cfg.seed, 3))

    sensor_params = cfg.lidar if cfg.sensor == "lidar" else cfg.itof
    try:
        caster = RayCaster(world.full)
        if cfg.sensor == "lidar":
            model: Lidar | Itof = Lidar(cfg.lidar, caster, _rng(cfg.seed, 1))
        else:
            model = Itof(cfg.itof, caster, _rng(cfg.seed, 2))
    except ValueError as exc:
        raise InputError(str(exc)) from exc
    rate = sensor_params.rate_hz
    n_scans = math.floor(traj.t[-1] * rate + 1e-9) + 1
    stamps = np.arange(n_scans) / rate
    with tqdm(total=n_scans, desc=f"sim {cfg.sensor}", unit="scan", disable=not progress or None,
              leave=False) as bar:
        scans = model.simulate(stamps, traj.t, traj.pose, bar.update)

    out_dir.mkdir(parents=True, exist_ok=True)
    gt_pose = _pose_at(traj, stamps)
    _write_log(log_path, cfg, sensor_params, stamps, gt_pose, scans, odo)
    (out_dir / "gt_traj.txt").write_text("".join(
        f"{START_STAMP_S + t:.6f} {x:.6f} {y:.6f} {th:.6f}\n" for t, (x, y, th) in zip(stamps, gt_pose)))
    save_map(world.walls, out_dir / "gt_walls.pgm", comment="rangeslam sim ground truth (walls)")
    save_map(world.full, out_dir / "world_full.pgm", comment="rangeslam sim world (walls + furniture)")
    odo_err = np.hypot(*(odo.pose[-1, :2] - np.array([np.interp(odo.t[-1], traj.t, traj.pose[:, 0]),
                                                       np.interp(odo.t[-1], traj.t, traj.pose[:, 1])])))
    meta = {
        "format": FORMAT,
        "world": cfg.world,
        "world_info": world.info,
        "sensor": cfg.sensor,
        "seed": cfg.seed,
        "furniture": cfg.furniture,
        "requested_duration_s": cfg.duration_s,
        "duration_s": round(float(traj.t[-1]), 6),
        "start_stamp_s": START_STAMP_S,
        "scans": int(n_scans),
        "odom_lines": len(odo.t),
        "trajectory_length_m": round(traj.length_m, 3),
        "waypoints": len(tour),
        "odometry_final_error_m": round(float(odo_err), 4),
        "sensor_params": _params_dict(sensor_params),
        "odometry_params": _params_dict(cfg.odometry),
        "planner_params": _params_dict(sp),
        "files": {"log": log_path.name, "gt_traj": "gt_traj.txt", "gt_walls": "gt_walls.yaml",
                  "world_full": "world_full.yaml"},
    }
    if cfg.sensor == "itof":
        meta["sensor_params"]["unambiguous_range_m"] = round(cfg.itof.unambiguous_range_m, 6)
    (out_dir / "meta.json").write_text(json.dumps(meta, indent=2, sort_keys=True) + "\n")
    return SimResult(log_path, out_dir, meta, traj, odo, stamps, scans)


def _rng(seed: int, stream: int) -> np.random.Generator:
    """Independent streams per component: changing one model never shifts another's noise."""
    return np.random.default_rng(np.random.SeedSequence([int(seed) & 0xFFFFFFFF, stream]))


def _params_dict(p: Any) -> dict[str, Any]:
    return {k: v for k, v in dataclasses.asdict(p).items()}


def _pose_at(traj: planner.Trajectory, stamps: np.ndarray) -> np.ndarray:
    th = np.unwrap(traj.pose[:, 2])
    x = np.interp(stamps, traj.t, traj.pose[:, 0])
    y = np.interp(stamps, traj.t, traj.pose[:, 1])
    t = (np.interp(stamps, traj.t, th) + math.pi) % (2 * math.pi) - math.pi
    return np.stack([x, y, t], axis=1)


def _write_log(path: Path, cfg: SimConfig, sp: LidarParams | ItofParams, stamps: np.ndarray,
               gt_pose: np.ndarray, scans: Any, odo: odometry.Odometry) -> None:
    if cfg.sensor == "lidar":
        lp = cfg.lidar
        lc = carmen.LaserConfig(carmen.LASER_TYPE["lidar"], lp.start_angle_rad,
                                lp.angle_increment_rad * (lp.beams - 1), lp.angle_increment_rad,
                                lp.max_range_m, lp.range_sigma_m, "{:.0f}")
    else:
        ip = cfg.itof
        lc = carmen.LaserConfig(carmen.LASER_TYPE["itof"], ip.start_angle_rad,
                                ip.angle_increment_rad * (ip.columns - 1), ip.angle_increment_rad,
                                ip.max_range_m, ip.sigma_floor_m, "{:.1f}")
    if cfg.log_no_return not in NO_RETURN_CODES:
        raise ValueError(f"log_no_return must be one of {', '.join(NO_RETURN_CODES)}")
    code = {"zero": 0.0, "max": lc.max_range_m, "max+1": lc.max_range_m + 1.0}[cfg.log_no_return]
    scale = float(cfg.log_amplitude_scale)
    if scale != 1.0:
        lc = dataclasses.replace(lc, remission_format="{:.6g}")
    lines = []
    k_odo = 0
    n_odo = len(odo.t)
    for i, t in enumerate(stamps):
        # ODOM lines up to and including this scan's time come first (ties: odometry before the scan).
        while k_odo < n_odo and odo.t[k_odo] <= t + 1e-9:
            lines.append(carmen.odom_line(odo.pose[k_odo], odo.tv[k_odo], odo.rv[k_odo], odo.accel[k_odo],
                                          START_STAMP_S + float(odo.t[k_odo])))
            k_odo += 1
        j = max(k_odo - 1, 0)
        ranges = np.where(scans.range_m[i] > 0.0, scans.range_m[i], code)
        lines.append(carmen.robotlaser1_line(lc, ranges, scans.amplitude[i] * scale, gt_pose[i],
                                             float(odo.tv[j]), float(odo.rv[j]), START_STAMP_S + float(t)))
    while k_odo < n_odo:
        lines.append(carmen.odom_line(odo.pose[k_odo], odo.tv[k_odo], odo.rv[k_odo], odo.accel[k_odo],
                                      START_STAMP_S + float(odo.t[k_odo])))
        k_odo += 1
    header = (f"# rangeslam sim: sensor {cfg.sensor}, world {cfg.world}, seed {cfg.seed}\n"
              "# ROBOTLASER1 poses are ground truth; ODOM lines are the simulated wheel odometry\n")
    path.parent.mkdir(parents=True, exist_ok=True)
    carmen.write_text(path, header + "\n".join(lines) + "\n")

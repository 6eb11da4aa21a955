"""The run record of a mission: one directory, written atomically, with a content digest.

Layout (format ``glider_mission.run_record/1``; docs/mission.md):

    <out>/record.npz   every per-step column (``FIELDS``) and the comms events
                       (``comms/events``, structured, ``COMMS_DTYPE``), numpy savez
    <out>/record.json  manifest: format, scenario (as run), seed, controller, git
                       revision, package versions, the digest, every leader
                       evaluation with its whole score table, the indicators, and
                       wall-clock figures (which are not part of the digest)

The digest is SHA-256 over the column names, dtypes, shapes and bytes in sorted order
(wall-clock columns excluded) plus the canonical JSON of the evaluations: two runs of
the same scenario and seed give the same digest, whatever the machine's speed.

Both files are written into a temporary sibling directory which then replaces the
target, so a crash or a kill never leaves a half-written record.
"""

from __future__ import annotations

import dataclasses
import enum
import hashlib
import json
import os
import pathlib
import shutil
import subprocess
import tempfile
from dataclasses import dataclass

import numpy as np

FORMAT = "glider_mission.run_record/1"

COMMS_DTYPE = np.dtype([("step_index", np.int64), ("kind", np.uint8), ("source", np.int16),
                        ("destination", np.int16), ("delivered", np.bool_), ("reason", np.uint8),
                        ("distance_m", np.float64)])

# name -> (unit, description). State columns have T + 1 rows (s_0 .. s_T); the others T.
FIELDS = {
    "state/t_s": ("s", "simulated time of s_k"),
    "state/x_m": ("m", "true position east, ENU mission frame"),
    "state/y_m": ("m", "true position north"),
    "state/depth_m": ("m", "true depth, positive down"),
    "state/heading_rad": ("rad", "true heading through water, ENU yaw"),
    "state/speed_mps": ("m/s", "true horizontal speed through water"),
    "state/pitch_rad": ("rad", "actual pitch magnitude"),
    "state/trim_ml": ("mL", "actual trim buoyancy magnitude"),
    "state/engine_ml": ("mL", "signed engine volume, positive up"),
    "state/phase": ("", "-1 dive, +1 climb"),
    "state/energy_j": ("J", "energy drawn since the start"),
    "state/current_mps": ("m/s", "true current at the glider [east, north, up]"),
    "state/in_silent_zone": ("", "true position inside a silent zone"),
    "control/pitch_cmd_rad": ("rad", "commanded pitch magnitude, applied over [t_k, t_k+1)"),
    "control/buoyancy_cmd_ml": ("mL", "commanded buoyancy magnitude"),
    "control/heading_cmd_rad": ("rad", "course held by the autopilot, ENU yaw"),
    "control/crab_angle_rad": ("rad", "pre-compensation crab angle included in the course"),
    "control/active": ("", "controller running (draws active power)"),
    "control/mode": ("", "0 DORMANT, 1 ACTIVE, 2 FALLBACK, 3 TRANSITION (reported mode)"),
    "control/transition_from_mode": ("", "mode being left while blending"),
    "control/transition_fraction": ("", "progress of the command blend [0, 1]"),
    "control/rui": ("", "Reconfiguration Urgency Index Psi [0, 1]"),
    "control/weight_scale_eta": ("", "eta(Psi) in [1, 1 + beta]"),
    "control/reachable": ("", "pre-compensation reachability check |Vc| sin(beta) <= |Vr|"),
    "control/current_estimate_mps": ("m/s", "controller's own current estimate [east, north]"),
    "control/solver_status": ("", "glider_msgs/ControlCommand SOLVER_*"),
    "control/solver_iterations": ("", "QP solver iterations"),
    "control/solve_time_s": ("s", "wall-clock solve time (diagnostic; not in the digest)"),
    "control/reference_age_steps": ("steps", "age of the leader prediction used; -1 none"),
    "control/believed_leader": ("", "leader index from the newest announcement delivered"),
    "control/predicted_positions_m": ("m", "shared prediction of step k, (T, N, Np + 1, 2), float32"),
    "control/pitch_clamped": ("", "the plant clamped the pitch command to Table 1's bounds"),
    "control/trim_clamped": ("", "the plant clamped the buoyancy command"),
    "leader/leader_index": ("", "the evaluator's leader after step k's evaluation"),
    "leader/evaluated": ("", "an evaluation ran at step k"),
    "comms/events": ("", "every message: step, kind (0 trajectory, 1 announcement, 2 report), source, "
                         "destination (index N = the evaluator node), delivered, reason (CommsEvent REASON_*), "
                         "distance_m"),
}

WALL_CLOCK_FIELDS = frozenset({"control/solve_time_s"})


class RecordError(ValueError):
    """A run record that cannot be read: names the file and what is wrong."""


@dataclass(frozen=True)
class RunRecord:
    """A record read back from disk.

    Attributes
    ----------
    path : pathlib.Path
    arrays : dict of str to ndarray
    manifest : dict
        record.json as parsed (JSON data, documented in docs/mission.md).
    """

    path: pathlib.Path
    arrays: dict
    manifest: dict

    @property
    def digest(self) -> str:
        return str(self.manifest["digest"])

    def scenario(self):
        """The scenario as run, reloaded (and validated) from the manifest's ``scenario_yaml``.

        The ``scenario`` mapping in the manifest is JSON, where the unbounded sides of a zone
        (+-inf) are null; the YAML text keeps them (``.inf``) and loads back equal.
        """
        import yaml

        from ocean_env.scenario import _StrictLoader, scenario_from_mapping

        text = self.manifest.get("scenario_yaml")
        if not isinstance(text, str):
            raise RecordError(f"{self.path / 'record.json'}: no scenario_yaml")
        return scenario_from_mapping(yaml.load(text, Loader=_StrictLoader))  # noqa: S506 (SafeLoader subclass)


def _jsonable(obj):
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: _jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, enum.Enum):
        return obj.name
    if isinstance(obj, np.ndarray):
        return [_jsonable(v) for v in obj.tolist()]
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        value = float(obj)
        return value if np.isfinite(value) else None
    return obj


def evaluations_json(evaluations) -> list:
    """Every evaluation as JSON data (enums by name, arrays as lists)."""
    return [_jsonable(ev) for ev in evaluations]


def record_digest(arrays: dict, evaluations_data: list) -> str:
    """SHA-256 of the deterministic content (see the module docstring)."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        if name in WALL_CLOCK_FIELDS:
            continue
        value = np.ascontiguousarray(arrays[name])
        h.update(f"{name}|{value.dtype.str}|{value.shape}|".encode())
        h.update(value.tobytes())
    h.update(json.dumps(evaluations_data, sort_keys=True, separators=(",", ":")).encode())
    return h.hexdigest()


def git_revision(repo: pathlib.Path | None = None) -> str:
    """The source tree's commit (with '+dirty' when it has changes), or 'unknown'."""
    repo = repo or pathlib.Path(__file__).resolve().parents[2]
    try:
        rev = subprocess.run(["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True, text=True,
                             timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(repo), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return rev + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def package_versions() -> dict:
    """Versions of the numerical dependencies and of this workspace's packages."""
    from importlib import metadata

    out = {}
    for dist in ("numpy", "scipy", "osqp", "daqp", "numba", "gsw", "mcap", "glider_mission", "glider_dmpc",
                 "glider_plant", "ocean_env", "glider_leader", "glider_ros", "glider_metrics", "glider_bag",
                 "glider_eval"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
    return out


def write_record(out_dir: str | os.PathLike, arrays: dict, comms_events: np.ndarray, evaluations,
                 manifest_extra: dict) -> pathlib.Path:
    """Write the record directory atomically; returns its path.

    Parameters
    ----------
    out_dir : path
        Target directory; replaced if it exists and holds a record, refused if it holds
        anything else (so a typo never deletes a user's folder).
    arrays : dict of str to ndarray
    comms_events : ndarray of COMMS_DTYPE
    evaluations : sequence of glider_leader.election.Evaluation
    manifest_extra : dict
        scenario, seed, controller, indicators, wall figures ...
    """
    out = pathlib.Path(out_dir)
    if out.exists():
        if not out.is_dir():
            raise RecordError(f"{out}: exists and is not a directory")
        if any(p.name not in ("record.npz", "record.json") for p in out.iterdir()):
            raise RecordError(f"{out}: exists and holds files other than a run record; choose another --out")
    out.parent.mkdir(parents=True, exist_ok=True)
    evaluations_data = evaluations_json(evaluations)
    columns = dict(arrays)
    columns["comms/events"] = np.asarray(comms_events, dtype=COMMS_DTYPE)
    digest = record_digest(columns, evaluations_data)
    manifest = {"format": FORMAT, "digest": digest, "git_revision": git_revision(),
                "package_versions": package_versions(),
                "fields": {k: {"unit": u, "description": d} for k, (u, d) in FIELDS.items()}}
    manifest.update(_jsonable(manifest_extra))
    manifest["evaluations"] = evaluations_data
    tmp = pathlib.Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        with open(tmp / "record.npz", "wb") as fh:
            np.savez_compressed(fh, **columns)
            fh.flush()
            os.fsync(fh.fileno())
        with open(tmp / "record.json", "w", encoding="utf-8") as fh:
            json.dump(manifest, fh, indent=1, sort_keys=True, allow_nan=False)
            fh.write("\n")
            fh.flush()
            os.fsync(fh.fileno())
        if out.exists():
            old = out.with_name(f".{out.name}.old-{os.getpid()}")
            os.replace(out, old)
            os.replace(tmp, out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, out)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return out


def read_record(path: str | os.PathLike) -> RunRecord:
    """Read a record directory; RecordError names the file and the problem."""
    root = pathlib.Path(path)
    manifest_path, data_path = root / "record.json", root / "record.npz"
    for p in (manifest_path, data_path):
        if not p.is_file():
            raise RecordError(f"{p}: missing (not a run record directory)")
    try:
        manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise RecordError(f"{manifest_path}: not valid JSON ({exc})") from exc
    if manifest.get("format") != FORMAT:
        raise RecordError(f"{manifest_path}: format {manifest.get('format')!r}, expected {FORMAT!r}")
    try:
        with np.load(data_path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except (OSError, ValueError, EOFError) as exc:
        raise RecordError(f"{data_path}: unreadable ({exc})") from exc
    return RunRecord(path=root, arrays=arrays, manifest=manifest)

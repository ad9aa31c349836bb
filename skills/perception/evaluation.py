"""Evaluation functions behind ``polar eval perception`` (clouds supplied by the caller).

Each ``evaluate_*`` takes cases the caller produced (from the simulator or
:mod:`skills.perception.synthetic`), runs the perception step, scores it with the ground
truth carried by the case (used only to score) and returns the JSON-ready dict of issue 5.
:func:`perception_report` assembles the whole ``{"registration", "segmentation",
"localisation", "timing_ms"}`` document.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from placer_core.geometry import FloatArray
from skills.perception.localisation import MapLocaliser, pose_error
from skills.perception.registration import ModelLibrary, complete_object
from skills.perception.segmentation import SegmentationConfig, area_iou, object_recall, segment_scene
from skills.perception.symmetry import Symmetry, detect_symmetry, rotation_error_deg

SUCCESS_ROT_DEG = 5.0
SUCCESS_TRANS_M = 0.01


@dataclass(frozen=True)
class RegistrationCase:
    """A fused partial cloud with its truth.

    Attributes:
        partial: (N, 3) fused partial cloud, hand frame.
        model_id: the true library model, or None for an object not in the library.
        hand2obj: (4, 4) true object pose in the hand (ignored when model_id is None).
        noise_level: label of the noise setting (e.g. 1.0 and 2.0 times Kinect).
        colors: (N, 3) the partial's colours in [0, 1], or None.
    """

    partial: FloatArray
    model_id: str | None
    hand2obj: FloatArray
    noise_level: float = 1.0
    colors: FloatArray | None = None


@dataclass(frozen=True)
class SegmentationCase:
    """A world-frame view with per-point truth labels and their kinds (floor/wall/area/object).

    ``origin``: (3,) world position of the sensor (what the robot knows of its own head), or
    None: then the segmentation's floor band is constant. ``colors``: (N, 3) RGB in [0, 1] of
    the points, or None: then thin objects in the floor band are not looked for by colour.
    """

    points: FloatArray
    labels: np.ndarray
    kinds: dict[int, str]
    origin: FloatArray | None = None
    colors: FloatArray | None = None


@dataclass(frozen=True)
class LocalisationCase:
    """A sensor-frame scan, the true base pose and the odometry guess."""

    scan: FloatArray
    world2base_true: FloatArray
    world2base_odom: FloatArray


@dataclass
class _Timer:
    samples: dict[str, list[float]] = field(default_factory=dict)

    def add(self, key: str, seconds: float) -> None:
        self.samples.setdefault(key, []).append(1000.0 * seconds)

    def medians(self) -> dict[str, float]:
        return {k: float(np.median(v)) for k, v in self.samples.items()}


def _median(x: Sequence[float]) -> float | None:
    return float(np.median(x)) if len(x) else None


def evaluate_registration(cases: Sequence[RegistrationCase], library: ModelLibrary, method: str | None = None,
                          symmetries: dict[str, Symmetry] | None = None) -> dict:
    """Registration metrics: success rate (correct id, rot < 5 deg modulo symmetry, trans < 1 cm).

    Returns:
        {"success_rate", "median_rmse_m", "median_rot_err_deg", "median_trans_err_m",
         "unmodelled_correct_rate", "per_noise_level": [...], "timing_ms": {...}, "failures": [rows]}
    """
    syms = dict(symmetries or {})
    timer = _Timer()
    rows = []
    for c in cases:
        t0 = time.perf_counter()
        obs = complete_object(c.partial, c.colors, library, method=method)
        timer.add("registration", time.perf_counter() - t0)
        row: dict = {"noise": c.noise_level, "known": c.model_id is not None, "model_id": c.model_id,
                     "pred": obs.model_id, "rmse": obs.rmse}
        if c.model_id is not None:
            if c.model_id not in syms:
                syms[c.model_id] = detect_symmetry(library.prepared(c.model_id).points)
            if obs.model_id == c.model_id:
                row["rot"] = rotation_error_deg(obs.hand2obj[:3, :3], c.hand2obj[:3, :3], syms[c.model_id])
                row["trans"] = float(np.linalg.norm(obs.hand2obj[:3, 3] - c.hand2obj[:3, 3]))
            row["ok"] = obs.model_id == c.model_id and row["rot"] < SUCCESS_ROT_DEG and row["trans"] < SUCCESS_TRANS_M
        else:
            row["ok"] = obs.model_id is None
        rows.append(row)

    def summary(rs: list[dict]) -> dict:
        known = [r for r in rs if r["known"]]
        new = [r for r in rs if not r["known"]]
        return {
            "n": len(known),
            "success_rate": float(np.mean([r["ok"] for r in known])) if known else None,
            "median_rmse_m": _median([r["rmse"] for r in known if r["pred"] is not None]),
            "median_rot_err_deg": _median([r["rot"] for r in known if "rot" in r]),
            "median_trans_err_m": _median([r["trans"] for r in known if "trans" in r]),
            "unmodelled_correct_rate": float(np.mean([r["ok"] for r in new])) if new else None,
        }

    out = summary(rows)
    out["per_noise_level"] = [{"noise_level": lv, **summary([r for r in rows if r["noise"] == lv])}
                              for lv in sorted({r["noise"] for r in rows})]
    out["timing_ms"] = timer.medians()
    # what failed, so a reader can see which objects and how (wrong model, rotation, translation)
    out["failures"] = [{k: (round(v, 4) if isinstance(v, float) else v) for k, v in r.items() if k != "known"}
                       for r in rows if not r["ok"]]
    return out


def evaluate_segmentation(cases: Sequence[SegmentationCase], config: SegmentationConfig | None = None) -> dict:
    """Mean best IoU over ground-truth areas (floor included) and object recall (IoU >= 0.5)."""
    ious: list[float] = []
    found: list[bool] = []
    timer = _Timer()
    for c in cases:
        t0 = time.perf_counter()
        seg = segment_scene(c.points, config, origin=c.origin, colors=c.colors)
        timer.add("segmentation", time.perf_counter() - t0)
        ious += list(area_iou(seg, c.labels, c.kinds).values())
        found += list(object_recall(seg, c.labels, c.kinds).values())
    return {"area_iou": float(np.mean(ious)) if ious else None,
            "object_recall": float(np.mean(found)) if found else None,
            "n_areas": len(ious), "n_objects": len(found), "timing_ms": timer.medians()}


def evaluate_localisation(cases: Sequence[LocalisationCase], localiser: MapLocaliser) -> dict:
    """Odometry vs corrected error (medians and maxima) over the cases."""
    odo, icp_t, icp_r, fails = [], [], [], 0
    timer = _Timer()
    for c in cases:
        t0 = time.perf_counter()
        loc = localiser.localise(c.scan, c.world2base_odom)
        timer.add("localisation", time.perf_counter() - t0)
        odo.append(pose_error(c.world2base_true, c.world2base_odom)[0])
        t, r = pose_error(c.world2base_true, loc.world2base)
        icp_t.append(t)
        icp_r.append(r)
        fails += int(not loc.ok)
    return {"odometry_err_m": _median(odo), "icp_err_m": _median(icp_t), "icp_err_deg": _median(icp_r),
            "icp_err_m_max": float(np.max(icp_t)) if icp_t else None, "failures": fails, "n": len(cases),
            "timing_ms": timer.medians()}


def perception_report(registration: dict, segmentation: dict, localisation: dict) -> dict:
    """The issue-5 JSON document from the three ``evaluate_*`` results (timings gathered)."""
    timing: dict[str, float] = {}
    for part in (registration, segmentation, localisation):
        timing.update(part.get("timing_ms", {}))
    strip = ("timing_ms",)
    return {"registration": {k: v for k, v in registration.items() if k not in strip},
            "segmentation": {k: v for k, v in segmentation.items() if k not in strip},
            "localisation": {k: v for k, v in localisation.items() if k not in strip},
            "timing_ms": timing}

"""Shared benchmark plumbing: medians, quantiles and the grasp errors every grasp bench reports
(JSON goes out through graspdiagram.atomic; what ran where is bench.provenance's RunRecord)."""

from __future__ import annotations

import math

import numpy as np


def median(values) -> float | None:
    values = [v for v in values if v is not None]
    return float(np.median(values)) if values else None


def quantile(values, q: float) -> float | None:
    values = [v for v in values if v is not None]
    return float(np.quantile(values, q)) if values else None


def grip_errors(row: dict) -> dict:
    """The judge's grasp errors (position_error in m, angle_error in rad; None: not measured) in
    the units and names bench imitation reports them."""
    pos, angle = row.get("position_error"), row.get("angle_error")
    return {"grip_error_cm": None if pos is None else round(100 * pos, 3),
            "grip_angle_deg": None if angle is None else round(math.degrees(angle), 2)}


def grip_summary(rows: list[dict]) -> dict:
    """Median and 90th percentile of the grip errors over the successful rows (a failed grasp's
    error says nothing about how well a held object is gripped)."""
    ok = [r for r in rows if r["success"]]
    return {
        "grip_error_cm_median": median(r["grip_error_cm"] for r in ok),
        "grip_error_cm_p90": quantile([r["grip_error_cm"] for r in ok], 0.9),
        "grip_angle_deg_median": median(r["grip_angle_deg"] for r in ok),
        "grip_angle_deg_p90": quantile([r["grip_angle_deg"] for r in ok], 0.9),
    }

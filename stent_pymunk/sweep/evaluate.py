"""The one place where a sweep calls into sizing, selection and the simulation.

Everything here is built on today's public API (:mod:`stent_pymunk.catalog`,
:mod:`stent_pymunk.scenario`, :mod:`stent_pymunk.simulation`). When the sizing verdicts become
traffic lights and the simulation gains a seal length, only this module changes:

* :func:`known_families` and :func:`devices_for_patient`: which catalog devices a plan means;
* :func:`evaluate_task`: one plain-data task in, one plain-data row out (the columns of
  :data:`stent_pymunk.sweep.table.COLUMNS`); ``seal_length_mm`` and ``lights`` are None until
  the API provides them;
* :func:`rank_key`: the order used for "which device ranks first" (choice stability).

Not for clinical use.
"""

from __future__ import annotations

import json
import math
import tempfile
import time
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..errors import InputError, SimulationUnstable

__all__ = ["known_families", "devices_for_patient", "evaluate_task", "rank_key", "versions"]


@lru_cache(maxsize=8)
def _catalog(path: str | None):
    from ..catalog import load_catalog

    return load_catalog(path)


def known_families(catalog_path: str | None = None) -> tuple[str, ...]:
    """Family keys of the catalog (the packaged one by default)."""
    return _catalog(catalog_path).families


def devices_for_patient(neck_mm: float, spec: dict) -> list[dict]:
    """The devices a plan evaluates on one patient, in a fixed order.

    For each family: the sizes whose IFU neck band contains the measured neck
    (:func:`stent_pymunk.catalog.candidates`, its default confidence filter), plus
    ``spec["neighbours"]`` sizes on each side of them; then one generic device per fixed
    diameter.

    Parameters
    ----------
    neck_mm : float
        Measured (nominal) neck diameter, mm (area-equivalent).
    spec : dict
        The plan's validated ``devices`` block.

    Returns
    -------
    list of dict
        ``id``, ``label``, ``family`` (None for a fixed diameter) and ``diameter_mm``.
    """
    from ..catalog import candidates

    cat = _catalog(spec["catalog"])
    out: list[dict] = []
    for fam in spec["families"]:
        sizes = sorted(cat.family(fam), key=lambda d: d.proximal_diameter_mm)
        hits = {c.device for c in candidates(cat, neck_mm, families=[fam]).candidates}
        keep = set()
        for i, d in enumerate(sizes):
            if d in hits:
                keep.update(range(max(0, i - spec["neighbours"]), i + spec["neighbours"] + 1))
        for i in sorted(k for k in keep if k < len(sizes)):
            d = sizes[i]
            out.append(
                {
                    "id": f"{fam}-{d.proximal_diameter_mm:g}",
                    "label": d.label,
                    "family": fam,
                    "diameter_mm": float(d.proximal_diameter_mm),
                }
            )
    for dia in spec["diameters_mm"]:
        out.append(
            {
                "id": f"fixed-{dia:g}",
                "label": f"generic {dia:g} mm",
                "family": None,
                "diameter_mm": float(dia),
            }
        )
    return out


@lru_cache(maxsize=1)
def versions() -> str:
    """Versions of Python and the packages a row depends on, as a JSON string."""
    from ..simulation import _versions

    return json.dumps(_versions(), sort_keys=True)


def _scene(task: dict, csv: Path):
    from ..scenario import scene_from_dict

    draws = task["draws"]
    params: dict = dict(draws["params"])
    if draws["tissue"] is not None:
        params["tissue"] = draws["tissue"]
    if draws["ep_kPa"] is not None:
        params["aorta_ep_N_per_cm2"] = draws["ep_kPa"] / 10.0  # 1 N/cm^2 = 10 kPa
    sim = {"engine": task["engine"], "quality": task["quality"]}
    if task["t_max_s"] is not None:
        sim["t_max_s"] = task["t_max_s"]
    return scene_from_dict(
        {
            "name": f"sweep-{task['task_id']}",
            "aorta": {
                "shape": "points",
                "points_file": str(csv),
                "n_nodes": task["n_wall_nodes"],
                "resample": True,
            },
            "stent": {
                "circumference_mm": math.pi * task["device"]["diameter_mm"],
                "n_nodes": task["n_stent_nodes"],
                "center_mm": [0.0, 0.0],
            },
            "params": params,
            "simulation": sim,
        }
    )


def evaluate_task(task: dict) -> dict:
    """Simulate one device in one sampled section; plain dict in, plain dict (a row) out.

    The measured polygon (centroid at the origin) is scaled by ``draws["scale"]`` (the true
    lumen under the diameter error), written to a points CSV in a private temporary folder
    (scenes read walls from files), and simulated with the task's Ep, tissue and Table 5.1
    draws. Bad scenes and unstable runs become rows with ``status`` ``"error"`` /
    ``"unstable"`` and a message; any other exception propagates (a bug, not a result).

    Parameters
    ----------
    task : dict
        From :func:`stent_pymunk.sweep.plan.expand`.

    Returns
    -------
    dict
        One value per column of :data:`stent_pymunk.sweep.table.COLUMNS`.
    """
    from .. import geometry as geo
    from ..simulation import simulate

    t0 = time.perf_counter()
    d = task["draws"]
    dev = task["device"]
    poly = np.asarray(task["polygon"], dtype=float) * d["scale"]
    true_neck = task["neck_mm"] * d["scale"]
    row = {
        "task_id": task["task_id"],
        "plan": task["plan"],
        "patient": task["patient"],
        "patient_source": task["patient_source"],
        "sample": task["sample"],
        "sample_id": task["sample_id"],
        "seed": task["seed"],
        "device": dev["id"],
        "device_label": dev["label"],
        "family": dev["family"],
        "device_diameter_mm": dev["diameter_mm"],
        "measured_neck_mm": task["neck_mm"],
        "scale": d["scale"],
        "true_neck_mm": true_neck,
        "oversize": dev["diameter_mm"] / true_neck - 1.0,
        "ep_kPa": d["ep_kPa"],
        "tissue": d["tissue"],
        "params": json.dumps(d["params"], sort_keys=True),
        "engine": task["engine"],
        "quality": task["quality"],
        "n_stent_nodes": task["n_stent_nodes"],
        "n_wall_nodes": task["n_wall_nodes"],
        "status": "ok",
        "verdict": None,
        "risk": None,
        "static_fits": None,
        "gap_area_mm2": None,
        "max_gap_mm": None,
        "apposition": None,
        "infolded": None,
        "seal_length_mm": None,  # not available from today's simulation (issue 12)
        "lights": None,  # not available from today's sizing (issue 11)
        "run_status": None,
        "steps": None,
        "message": None,
        "wall_time_s": 0.0,
        "versions": versions(),
    }
    try:
        with tempfile.TemporaryDirectory(prefix="stent_sweep_") as tmp:
            csv = geo.write_points(Path(tmp) / "section.csv", poly)
            res = simulate(_scene(task, csv))
    except SimulationUnstable as exc:
        row.update(status="unstable", message=str(exc))
    except InputError as exc:
        row.update(status="error", message=str(exc))
    else:
        seal = res.seal.to_dict()  # JSON-safe: None instead of NaN/inf
        row.update(
            verdict="sealed" if seal["sealed"] else "not sealed",
            risk=res.risk.to_dict()["value"],
            static_fits=None if res.static is None else bool(res.static.all_fit),
            gap_area_mm2=seal["gap_area_mm2"],
            max_gap_mm=seal["max_gap_mm"],
            apposition=seal["apposition"],
            infolded=seal["infolded"],
            run_status=res.raw.status,
            steps=int(res.raw.steps),
        )
    row["wall_time_s"] = time.perf_counter() - t0
    return row


def rank_key(row: dict) -> tuple:
    """Sort key of the device ranking within one patient and sample (first = chosen).

    Today's rule of ``select`` (:mod:`stent_pymunk.selection`): risk ascending; ties: smaller
    absolute oversize, then the device id; rows without a risk (unstable, error) last.
    """
    r = row.get("risk")
    return (r is None, math.inf if r is None else r, abs(row["oversize"]), row["device"])

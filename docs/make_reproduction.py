"""Write ``docs/reproduction.md``: the report's chapter 2-3 numbers recomputed by the tool.

Run from the repository root::

    PYTHONPATH=. .venv/bin/python docs/make_reproduction.py

``tests/test_reproduction.py`` regenerates the page and asserts it equals the committed
file, and checks the numbers of :func:`reproduction_numbers` against hand computations.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

if __package__ in (None, ""):  # run as a script: make the repository importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from stent_pymunk.laws.aorta import EP_PRESETS  # noqa: E402
from stent_pymunk.laws.ring import (  # noqa: E402
    DEFAULT_SLICE_HEIGHT_MM,
    hoop_edge_stiffness_from_ep,
)
from stent_pymunk.laws.stent import (  # noqa: E402
    REPORT_STENT_DIAMETER_MM,
    REPORT_STENT_LAW_POINTS,
    TABLE_2_1,
    report_stent_law,
)
from stent_pymunk.sizing.formulas import (  # noqa: E402
    BLOOD_DENSITY_KG_M3,
    REPORT_A0_M2,
    REPORT_C_MAX_M_S,
    REPORT_PRINTED_BLOOD_DENSITY,
    bramwell_hill_wave_speed,
    ep_from_wave_speed,
    equivalent_diameter_mm,
    moens_korteweg_pressure,
    rigid_tube_pressure,
    stent_ep_rigid_tube,
    wave_speed_check,
)
from stent_pymunk.sizing.verdicts import PWV_PLAUSIBLE_M_S  # noqa: E402
from stent_pymunk.units import (  # noqa: E402
    m2_to_mm2,
    mm2_to_m2,
    mm_to_m,
    mmhg_to_pa,
    pa_to_mmhg,
    pa_to_n_per_cm2,
)

__all__ = ["OUTPUT", "PWV_BAND_M_S", "reproduction_numbers", "reproduction_markdown", "main"]

OUTPUT = Path(__file__).with_name("reproduction.md")
#: Measured aortic pulse wave velocities, m/s: the plausible band of ``wave_speed_check``
#: (4-12 m/s [JCMR2021; RefValues2010]) with the upper end widened by 0.5 m/s so that the
#: aneurysmal preset (12.2 m/s) counts as "at the upper end".
PWV_BAND_M_S = (PWV_PLAUSIBLE_M_S[0], PWV_PLAUSIBLE_M_S[1] + 0.5)
#: Readings of eq. (2.2)-(2.3) tried on Table 2.1: (key, label, radius, force_factor).
TABLE21_READINGS = (
    ("tube_2F", "r_v = D_t/2, 2F (as printed)", "tube", 2.0),
    ("initial_2F", "r_v = D_i/2, 2F (as printed)", "initial", 2.0),
    ("initial_4F", "r_v = D_i/2, 4F (F per half)", "initial", 4.0),
    ("freebody_total", "free body, F total: F/(l D_t)", "tube", 0.5),
    ("freebody_seam", "free body, F per seam: 2F/(l D_t)", "tube", 1.0),
)
#: Reported Ep is printed with one decimal: a reading "reproduces" it within half a unit.
ROUNDING_N_PER_CM2 = 0.05
FIG31_DIAMETERS_MM = (12.0, 14.0, 16.0, 17.84, 18.0, 20.0, 22.0)


def reproduction_numbers() -> dict:
    """Every number the page shows, computed by the package (SI unless the key says).

    Returns
    -------
    dict
        Nested dict: ``presets``, ``table21``, ``example31``, ``fig31``, ``law``, ``ring``.
    """
    rho, rho_p = BLOOD_DENSITY_KG_M3, REPORT_PRINTED_BLOOD_DENSITY
    out: dict = {}
    out["presets"] = {
        name: {
            "ep_n_per_cm2": p.ep_n_per_cm2,
            "ep_pa": p.ep_pa,
            "c_m_s": bramwell_hill_wave_speed(p.ep_pa, rho),
            "c_printed_rho_m_s": bramwell_hill_wave_speed(p.ep_pa, rho_p),
        }
        for name, p in EP_PRESETS.items()
    }
    di = mm_to_m(REPORT_STENT_DIAMETER_MM)
    rows = []
    for r in TABLE_2_1:
        dt = di * (1.0 - r.deformation)
        eps = {
            key: pa_to_n_per_cm2(
                stent_ep_rigid_tube(r.force_n, r.length_m, dt, di, radius=rad, force_factor=k)
            )
            for key, _, rad, k in TABLE21_READINGS
        }
        matches = [
            key
            for key, v in eps.items()
            if abs(v - r.ep_reported_n_per_cm2) <= ROUNDING_N_PER_CM2 + 1e-9
        ]
        rows.append(
            {
                "deformation": r.deformation,
                "tube_diameter_mm": dt * 1e3,
                "force_n": r.force_n,
                "ep_reported": r.ep_reported_n_per_cm2,
                "ep": eps,
                "matches": matches,
                "pressure_reported_pa": r.ep_reported_n_per_cm2 * 1e4 * r.deformation,
                "pressure_tube_2F_pa": rigid_tube_pressure(r.force_n, r.length_m, dt / 2.0),
            }
        )
    out["table21"] = rows
    a, a0, c = 2.5e-4, REPORT_A0_M2, REPORT_C_MAX_M_S
    target_pa = 5.8 * 101325.0 / 760.0
    ln = math.log(a / a0)
    d0 = equivalent_diameter_mm(m2_to_mm2(a0))
    out["example31"] = {
        "a0_diameter_mm": d0,
        "a_diameter_mm": equivalent_diameter_mm(m2_to_mm2(a)),
        "area_of_18mm_m2": mm2_to_m2(math.pi * 9.0**2),
        "p_printed_rho_mmhg": pa_to_mmhg(moens_korteweg_pressure(a, a0, c, rho_p)),
        "p_si_rho_mmhg": pa_to_mmhg(moens_korteweg_pressure(a, a0, c, rho)),
        "p_si_rho_kpa": moens_korteweg_pressure(a, a0, c, rho) / 1e3,
        "p_printed_rho_at_18mm_mmhg": pa_to_mmhg(
            moens_korteweg_pressure(mm2_to_m2(math.pi * 81.0), a0, c, rho_p)
        ),
        "rho_c2_needed_pa": target_pa / ln,
        "rho_needed_at_c25": target_pa / ln / c**2,
        "c_needed_at_rho_printed": math.sqrt(target_pa / ln / rho_p),
        "linear_d_printed_rho_mmhg": pa_to_mmhg(2 * rho_p * c * c * (math.sqrt(a / a0) - 1)),
        "linear_d18_printed_rho_mmhg": pa_to_mmhg(2 * rho_p * c * c * (18.0 / d0 - 1)),
        "ep_implied_by_c25_pa": ep_from_wave_speed(c, rho),
        "ep_implied_by_c25_printed_rho_pa": ep_from_wave_speed(c, rho_p),
        "report_stent_law_at_18mm_mmhg": pa_to_mmhg(report_stent_law().pressure_pa(18.0)),
    }
    out["fig31"] = [
        {
            "d_mm": d,
            "p_printed_rho_mmhg": pa_to_mmhg(
                moens_korteweg_pressure(mm2_to_m2(math.pi * d * d / 4), a0, c, rho_p)
            ),
            "p_si_rho_mmhg": pa_to_mmhg(
                moens_korteweg_pressure(mm2_to_m2(math.pi * d * d / 4), a0, c, rho)
            ),
        }
        for d in FIG31_DIAMETERS_MM
    ]
    law = report_stent_law()
    out["law"] = [
        {"d_mm": d, "p_pa": p, "p_mmhg": pa_to_mmhg(p), "source": s}
        for d, p, s in REPORT_STENT_LAW_POINTS
    ]
    out["law_nominal_mm"] = law.nominal_diameter_mm
    stent_ep = [r.ep_reported_n_per_cm2 for r in TABLE_2_1]
    out["stiffness_ratio"] = {
        name: (p.ep_n_per_cm2 / max(stent_ep), p.ep_n_per_cm2 / min(stent_ep))
        for name, p in EP_PRESETS.items()
    }
    out["ring"] = {
        name: hoop_edge_stiffness_from_ep(p.ep_pa, 12.0, 32, DEFAULT_SLICE_HEIGHT_MM)
        for name, p in EP_PRESETS.items()
    }
    return out


def _f(x: float, nd: int = 2) -> str:
    return f"{x:.{nd}f}"


def _anchored() -> list[tuple[float, float]]:
    """(Ep, aortic pressure) of the old criterion with A0 anchored at 80 mmHg, D = 24 mm."""
    area = mm2_to_m2(math.pi * 12.0**2)
    p_ref = mmhg_to_pa(80.0)
    out = []
    for ep in sorted(p.ep_pa for p in EP_PRESETS.values()):
        c = float(bramwell_hill_wave_speed(ep))
        a0 = area * math.exp(-p_ref / (BLOOD_DENSITY_KG_M3 * c * c))
        out.append((ep, float(moens_korteweg_pressure(area, a0, c))))
    return out


def reproduction_markdown() -> str:
    """Return the markdown of ``docs/reproduction.md``."""
    n = reproduction_numbers()
    lo, hi = PWV_BAND_M_S
    L: list[str] = []
    w = L.append
    w("# Reproduction of the report's chapters 2 and 3")
    w("")
    w("<!-- Generated by docs/make_reproduction.py; do not edit by hand. -->")
    w("")
    w(
        "Every number of chapters 2-3 that can be recomputed, recomputed by "
        "`stent_pymunk.sizing` / `stent_pymunk.laws`, next to the report's value. "
        "Regenerate with `PYTHONPATH=. .venv/bin/python docs/make_reproduction.py`; "
        "`tests/test_reproduction.py` fails if this page and the code drift apart."
    )
    w("")
    w(
        f"Blood density: the report prints rho = {REPORT_PRINTED_BLOOD_DENSITY} kg/m^3 "
        "(section 3.3). That is a units error for 1.05 g/cm^3; the tool uses "
        f"rho = {BLOOD_DENSITY_KG_M3:.0f} kg/m^3. Both are shown where it matters."
    )
    w("")
    # ---- presets
    w("## 1. Aortic Ep presets (section 2.1) and their wave speed")
    w("")
    w(
        "Bramwell-Hill with Ep defined on the diameter (eq. 2.1): dA/A = 2 dD/D, so "
        "A dP/dA = Ep/2 and c = sqrt(Ep / (2 rho)). Measured aortic pulse wave velocity is "
        f"about 4-12 m/s [JCMR2021; RefValues2010]; the consistency band used here is "
        f"{lo:g}-{hi:g} m/s."
    )
    w("")
    w(
        "| preset | report Ep (N/cm^2) | Ep (kPa) | c, rho = 1050 (m/s) | in band "
        + "| c, rho = 1.05 (m/s) |"
    )
    w("|---|---:|---:|---:|---|---:|")
    for name, p in n["presets"].items():
        ok = "yes" if lo <= p["c_m_s"] <= hi else "no"
        w(
            f"| {name} | {p['ep_n_per_cm2']:.1f} | {p['ep_pa'] / 1e3:.0f} | {_f(p['c_m_s'])} "
            f"| {ok} | {p['c_printed_rho_m_s']:.0f} |"
        )
    w("")
    w(
        "All four presets give physiological wave speeds with rho = 1050 kg/m^3 (the "
        "aneurysmal one, 12.2 m/s, at the top of the range). With the printed 1.05 kg/m^3 "
        "they would be sqrt(1000) = 32 times too fast. The Ep values themselves "
        "(MacSweeney 1992) are as the report prints them: the paper was not found in any "
        "stored source (unverified)."
    )
    w("")
    # ---- table 2.1
    di = REPORT_STENT_DIAMETER_MM
    w("## 2. Table 2.1: stent Ep from the rigid-tube test (eq. 2.2-2.3)")
    w("")
    w(
        f"D_i = {di:g} mm, l = 0.12 m, D_t = (1 - deformation) D_i. The wall thickness h "
        "cancels. Eq. (2.3) as printed is Ep = (2F / (l r_v)) / ((D_i - D_t)/D_i) and does "
        "not say whether r_v is the initial or the tube radius, nor whether F is the total "
        "force or the force per tube half. Recomputed Ep in N/cm^2 for each reading "
        f"(a match is within +-{ROUNDING_N_PER_CM2} of the printed one-decimal value):"
    )
    w("")
    head = " | ".join(lab for _, lab, _, _ in TABLE21_READINGS)
    w(f"| deformation | D_t (mm) | F (N) | reported | {head} | reproduced by |")
    w("|---" * (5 + len(TABLE21_READINGS)) + "|")
    for r in n["table21"]:
        vals = " | ".join(_f(r["ep"][k]) for k, _, _, _ in TABLE21_READINGS)
        m = ", ".join(r["matches"]) if r["matches"] else "none"
        w(
            f"| {r['deformation']:.0%} | {_f(r['tube_diameter_mm'])} | {r['force_n']:.1f} "
            f"| {r['ep_reported']:.1f} | {vals} | {m} |"
        )
    w("")
    t = n["table21"]
    w("Findings:")
    w("")
    w(
        f"- **65 % row (2.4)** follows from eq. (2.3) as printed with r_v = the tube radius "
        f"D_t/2 and F the measured force: {_f(t[2]['ep']['tube_2F'])}."
    )
    w(
        f"- **30 % row (2.9)** follows only if r_v = the initial radius D_i/2 and the force "
        f"is doubled (4F: F read as the force on each tube half): {_f(t[1]['ep']['initial_4F'])}. "
        "(Algebraically the same as r_v = D_t/2, 4F, with the strain taken on D_t.) With the "
        f"65 % row's reading it would be {_f(t[1]['ep']['tube_2F'])}."
    )
    w(
        "- **10 % row (2.1)** follows from none of the readings: "
        f"{_f(t[0]['ep']['tube_2F'])} (tube radius) or {_f(t[0]['ep']['initial_2F'])} "
        "(initial radius). It would need F = "
        f"{2.1 / t[0]['ep']['tube_2F'] * t[0]['force_n']:.2f} N instead of 2.0 N. The printed "
        f"2.1 equals the 30 % row under the 65 % row's reading ({_f(t[1]['ep']['tube_2F'])}), "
        "which suggests a shifted cell; that is a guess, not a finding."
    )
    w(
        "- **No single reading reproduces all three rows.** With r_v = D_i/2 the 10 % and "
        "30 % rows must be equal (same F / (D_i - D_t)), yet the table prints 2.1 and 2.9."
    )
    w(
        "- A free-body balance of a tube half gives P = F/(l D_t) for a total clamping force "
        f"(Ep {_f(t[0]['ep']['freebody_total'])} / {_f(t[1]['ep']['freebody_total'])} / "
        f"{_f(t[2]['ep']['freebody_total'])}) or 2F/(l D_t) for F per seam "
        f"({_f(t[0]['ep']['freebody_seam'])} / {_f(t[1]['ep']['freebody_seam'])} / "
        f"{_f(t[2]['ep']['freebody_seam'])}): eq. (2.2) as printed is 2-4 times that, so the "
        "report's stent Ep may be overestimated by that factor."
    )
    w(
        "- The metallic-stent value 0.87 N/cm^2 is a literature value (report ref. [12]); no "
        "number of the report lets it be recomputed."
    )
    w("")
    rat = n["stiffness_ratio"]
    w(
        "Stiffness ratio aorta/stent (report section 2.2: 'a factor 10'), with the stent's "
        "printed Ep 2.1-2.9 N/cm^2: "
        + "; ".join(f"{k} {a:.1f}-{b:.1f}" for k, (a, b) in rat.items())
        + ". A factor 10 holds for the aneurysmal wall, not for a young normal aorta (1.4-1.9)."
    )
    w("")
    # ---- example 3.1
    e = n["example31"]
    w("## 3. Example 3.1 (eq. 3.2-3.4) and figure 3.1")
    w("")
    w(
        "Eq. (3.3) dA/dP = A/(rho c^2) has the solution A(P) = A0 exp(P/(rho c^2)) (eq. 3.4; "
        "the printed exponent -(-1/(c^2 rho))P is the same with a double minus), so "
        "P(A) = rho c^2 ln(A/A0). Report inputs: c_max = 25 m/s, A0 = 1e-4 m^2, A = 2.5e-4 m^2."
    )
    w("")
    w("| quantity | report | tool | note |")
    w("|---|---|---|---|")
    w(f"| diameter of A0 = 1e-4 m^2 | - | {_f(e['a0_diameter_mm'])} mm | D = 2 sqrt(A/pi) |")
    w(
        f"| diameter of A = 2.5e-4 m^2 | 18 mm | {_f(e['a_diameter_mm'])} mm | a circle of "
        f"18 mm has A = {e['area_of_18mm_m2']:.3e} m^2 |"
    )
    w(
        f"| P(A), rho = 1.05 kg/m^3 (as printed) | 5.8 mmHg | {_f(e['p_printed_rho_mmhg'])} mmHg "
        f"| at exactly 18 mm: {_f(e['p_printed_rho_at_18mm_mmhg'])} mmHg |"
    )
    w(
        f"| P(A), rho = 1050 kg/m^3 (SI) | 5.8 mmHg | {e['p_si_rho_mmhg']:.0f} mmHg "
        f"({e['p_si_rho_kpa']:.0f} kPa) | 1000 times the printed-density value |"
    )
    w(
        f"| rho c^2 that would give 5.8 mmHg | - | {e['rho_c2_needed_pa']:.0f} Pa | "
        f"rho = {e['rho_needed_at_c25']:.2f} kg/m^3 at c = 25, or c = "
        f"{e['c_needed_at_rho_printed']:.1f} m/s at rho = 1.05 |"
    )
    w(
        f"| Ep implied by c = 25 m/s, Ep = 2 rho c^2 | - | "
        f"{pa_to_n_per_cm2(e['ep_implied_by_c25_pa']):.0f} N/cm^2 (rho = 1050) | "
        "4 times the aneurysmal preset; measured PWV is 4-12 m/s |"
    )
    w(
        f"| stent at 18 mm, figure 2.2 (metallic stent) | about 10 mmHg | - | read off a "
        f"figure; the report's 46 mm stent law gives {e['report_stent_law_at_18mm_mmhg']:.0f} "
        "mmHg at 18 mm |"
    )
    w("")
    w("Findings:")
    w("")
    w(
        "- **5.8 mmHg is not reproduced** by the Moens-Korteweg solution with either density: "
        f"{_f(e['p_printed_rho_mmhg'])} mmHg with the printed 1.05 kg/m^3, "
        f"{e['p_si_rho_mmhg']:.0f} mmHg with 1050 kg/m^3. The nearest other reading, the "
        "linearised diameter law P = 2 rho c^2 (D/D0 - 1) with rho = 1.05, gives "
        f"{_f(e['linear_d_printed_rho_mmhg'])} (A = 2.5e-4) or "
        f"{_f(e['linear_d18_printed_rho_mmhg'])} mmHg (D = 18 mm): close, but not what the "
        "report says it computed."
    )
    w(
        "- The example's conclusion (stent 10 mmHg > aorta 5.8 mmHg, so the stent fits) rests "
        "on the density error. In SI the aortic pressure at A = 2.5 A0 is about "
        f"{e['p_si_rho_kpa']:.0f} kPa and no stent fits; with c = 25 m/s the wall is far "
        "stiffer than any aorta, and a 2.5-fold area change is outside the small-strain "
        "assumptions of Moens-Korteweg anyway."
    )
    w("")
    w("**Why the criterion is no longer a sizing rule** (`docs/criteria.md`).")
    w("")
    w(
        "- Anchoring A0 so that the imaged area is the one at diastolic 80 mmHg (the only "
        "anchoring a patient's scan allows) makes the aortic side of the comparison equal "
        "80 mmHg exactly, whatever rho, c or Ep: "
        + ", ".join(f"Ep {ep / 1e3:.0f} kPa -> {pa_to_mmhg(p):.2f} mmHg" for ep, p in _anchored())
        + ". The test was 'stent pressure > 80 mmHg'."
    )
    w(
        "- After EVAR the blood pressure still acts inside the graft; the stent only adds "
        "contact pressure and never has to hold the aorta open alone. The criterion left every "
        "verdict, score and table; `sizing.formulas.wave_speed_check` keeps the formula as a "
        "consistency check between Ep and the pulse-wave velocity: "
        + wave_speed_check(ep_from_wave_speed(REPORT_C_MAX_M_S)).message
        + "."
    )
    w("")
    w(
        "Figure 3.1 (pressure against diameter for A0 = 1e-4 m^2, c = 25 m/s). The image is "
        "not in the stored text of the report, so its values cannot be compared; the curve "
        "the report's inputs give, for comparison by eye:"
    )
    w("")
    w("| D (mm) | P, rho = 1.05 (mmHg) | P, rho = 1050 (mmHg) |")
    w("|---:|---:|---:|")
    for r in n["fig31"]:
        w(f"| {r['d_mm']:.2f} | {_f(r['p_printed_rho_mmhg'])} | {r['p_si_rho_mmhg']:.0f} |")
    w("")
    # ---- default law
    w("## 4. Default stent pressure-diameter law (`report_stent_law`)")
    w("")
    w(
        f"Nominal diameter {n['law_nominal_mm']:g} mm; monotone cubic (PCHIP) between the "
        "points, linear outside. Positive pressure = the stent pushes outward (compressed)."
    )
    w("")
    w("| D (mm) | P (Pa) | P (mmHg) | provenance |")
    w("|---:|---:|---:|---|")
    for r in n["law"]:
        w(f"| {r['d_mm']:.2f} | {r['p_pa']:.0f} | {r['p_mmhg']:.1f} | {r['source']} |")
    w("")
    w(
        "The three Table 2.1 points use the pressure the report's own Ep implies "
        "(P = Ep x eps); under the 65 % row's reading of eq. (2.2) the pressures would be "
        + " / ".join(f"{r['pressure_tube_2F_pa']:.0f}" for r in n["table21"])
        + " Pa instead of "
        + " / ".join(f"{r['pressure_reported_pa']:.0f}" for r in n["table21"])
        + " Pa. Between 10 % and 65 % compression the data show no softening: the stent's "
        "Ep stays 2.1-2.9 N/cm^2. The stiff limbs near full collapse and past nominal come "
        "only from the shape of figure 2.2 (Wang & Ravi-Chandar 2004) and are assumptions."
    )
    w("")
    # ---- ring
    w("## 5. Ring hoop stiffness of the presets (physio mode)")
    w("")
    w(
        f"k_edge = Ep R h / L0, L0 = 2 R sin(pi/N), for R = 12 mm, N = 32, h = "
        f"{DEFAULT_SLICE_HEIGHT_MM:g} mm (engine units kg/s^2 = N/m):"
    )
    w("")
    w("| preset | k_edge (N/m) |")
    w("|---|---:|")
    for name, k in n["ring"].items():
        w(f"| {name} | {k:.1f} |")
    w("")
    w(
        "For comparison, Table 5.1 of the report tunes the aorta's linear springs to "
        "0-0.2 N/m (`params.REPORT_RANGES`), 4-5 orders of magnitude below these values: the "
        "report's dynamic model is not calibrated to the wall moduli of its own chapter 2."
    )
    return "\n".join(L) + "\n"


def main() -> int:
    """Write :data:`OUTPUT`."""
    OUTPUT.write_text(reproduction_markdown(), encoding="utf-8")
    print(f"wrote {OUTPUT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The model-gap verdict in words (solver/gap/report.py ``verdict_sentence``), which
report.html leads with and the viewer shows (tests/test_viewer_gap_words.py): one sentence per
verdict, naming the mount and giving the main quantity in display units, on set reports."""

from __future__ import annotations

import pytest

from solver.gap.report import verdict_sentence


def _eff(type_, main, value, std=0.01, **kw) -> dict:
    params = kw.pop("parameters", {main: {"value": value, "std": std, "unit": "", "identified": True}})
    return {
        "type": type_,
        "label": type_,
        "mount": None,
        "mounts": None,
        "axis": None,
        "variant": None,
        "main": {"name": main, "value": value, "std": std},
        "parameters": params,
        "dbic": 100.0,
        **kw,
    }


BAND = {"before": {"table": {"band_labels": ["20.0-26.7 Hz", "26.7-33.3 Hz", "33.3-40.0 Hz"]}}}
WHERE = {"channels": ["LHM_ch_z", "F_LHM_w"], "bands": ["33.3-40.0 Hz"], "side": "chassis", "mount": "LHM"}
SCALE = _eff("mount_stiffness_scale", "scale", 1.3, mount="LHM", axis="w", variant="dynamic")
CASES = [
    ({**BAND, "verdict": "effect", "effects": [SCALE]}, "LHM's stiffness along w is 30 % higher than modelled."),
    (
        {**BAND, "verdict": "effect", "effects": [{**SCALE, "mount": None, "mounts": ["LHM", "RHM"], "axis": "all"}]},
        "LHM and RHM share a stiffness in every direction 30 % higher than modelled.",
    ),
    (
        {**BAND, "verdict": "effect", "effects": [_eff("damping", "loss_angle_delta_deg", 2.5, mount="RHM")]},
        "RHM's loss angle is 2.5 ° higher than modelled.",
    ),
    (
        {**BAND, "verdict": "effect", "effects": [_eff("frequency_stiffening", "stiffening_ratio", 1.2, mount="LHM")]},
        "LHM's dynamic stiffness rises with frequency: 20 % more at 40 Hz than at 20 Hz.",
    ),
    (
        {
            **BAND,
            "verdict": "partial",
            "first_effect_removed": 0.95,
            "remaining": {"where": WHERE},
            "effects": [_eff("body_mode", "frequency_hz", 34.2)],
        },
        "The body has a flexible mode at 34.2 Hz. This explains most of the misfit (95 %). The rest is in "
        "channels LHM_ch_z, F_LHM_w; 33.3–40.0 Hz; the chassis side; around LHM.",
    ),
    (
        {
            **BAND,
            "verdict": "ambiguous",
            "effects": [SCALE],
            "discriminating_measurements": [{}],
            "ambiguous_with": [SCALE, _eff("bracket_compliance", "min_stiffness", 2e5, mount="LHM")],
        },
        "The data cannot tell apart: LHM's stiffness along w is 30 % higher than modelled; or LHM sits on a "
        "compliant bracket of 200 N/mm along its softest axis. The measurements below would.",
    ),
    (
        {**BAND, "verdict": "effect", "effects": [_eff("excitation", "gas_torque_scale", 0.8, variant="gas")]},
        "The gas torque is 20 % lower than modelled.",
    ),
    (
        {
            **BAND,
            "verdict": "unexplained",
            "effects": [],
            "unexplained": {"reason": "nothing clears the threshold", "where": WHERE},
        },
        "No effect of the library explains the gap: nothing clears the threshold. The misfit is largest in "
        "channels LHM_ch_z, F_LHM_w; 33.3–40.0 Hz; the chassis side; around LHM.",
    ),
    (
        {
            **BAND,
            "verdict": "weak",
            "before": {**BAND["before"], "gap_sigma": 3.27},
            "effects": [SCALE],
            "ambiguous_with": [SCALE, _eff("damping", "loss_angle_delta_deg", 2.5, mount="RHM")],
            "discriminating_measurements": [{}],
        },
        "The model is close to the measurement: its gap is 3.3 standard deviations of the noise. It looks most "
        "like this: LHM's stiffness along w is 30 % higher than modelled (or: RHM's loss angle is 2.5 ° higher than "
        "modelled). A gap this small cannot tell it from an effect outside the library: less noise or more channels "
        "would, as would the measurements below.",
    ),
    (
        {**BAND, "verdict": "none", "effects": []},
        "The model agrees with the measurement within its noise: no effect is missing.",
    ),
]


@pytest.mark.parametrize("report, want", CASES)
def test_each_verdict_reads_as_its_sentence(report, want):
    assert verdict_sentence(report) == want

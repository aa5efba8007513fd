"""What ``navlab tune`` leaves behind: figures of each experiment and the gains saved to a file."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml
from matplotlib.figure import Figure
from numpy.typing import NDArray

from navlab.apps.tune_flights import AXES, MODEL_RULES
from navlab.config import load_arena
from navlab.control import ControllerConfig, PidGains, ThrottleMode
from navlab.errors import InputError
from navlab.files import read_yaml, write_atomic
from navlab.viz.figures import gain_units, relay_figure, tune_step_figure

if TYPE_CHECKING:
    from navlab.apps.tune import AxisTune

__all__ = ["output_unit", "save_gains", "tune_figures"]

FloatArray = NDArray[np.float64]


def output_unit(axis: str, config: ControllerConfig) -> str:
    """Unit of an axis's PID output: ``"m/s"`` (altitude-hold z: climb rate) or ``"µs"``."""
    return "m/s" if axis == "z" and config.throttle_mode == ThrottleMode.ALT_HOLD else "µs"


def _gains_text(gains: PidGains, unit: str) -> str:
    kp, ki, kd = gain_units(unit)
    return f"kp {gains.kp:.4g} {kp}, ki {gains.ki:.4g} {ki}, kd {gains.kd:.4g} {kd}"


def _origin_text(tune: AxisTune, name: str, unit: str) -> str:
    if name == "default":
        return "the shipped defaults"
    if name == "iterative":
        return "the paper's iterative tuner"
    if name in MODEL_RULES:
        return "designed on the model fitted to the relay record"
    u = tune.ultimate
    if u is None:
        return f"rule {name}"
    origin = "fitted model" if u.source == "model" else "relay's describing function"
    kp_unit = gain_units(unit)[0]
    return f"rule {name} on Ku = {u.ku:.4g} {kp_unit}, Tu = {u.tu_s:.3g} s ({origin})"


def tune_figures(
    tune: AxisTune, config: ControllerConfig, *, sim: bool = True
) -> dict[str, Figure]:
    """The figures of one tuned axis, by file name: ``relay_AXIS.png`` and ``step_AXIS_RULE.png``.

    The relay figure is titled with the ultimate point the rules used (``tune.ultimate``:
    the fitted model's, or the relay's own when there is no model) and also gives the
    describing-function estimate; every step figure's title gives its gains with units.

    Parameters
    ----------
    tune : AxisTune
    config : ControllerConfig
        The configuration flown (its throttle mode sets z's output unit).
    sim : bool
        The positions are the simulator's truth (True) or the estimate (hardware).
    """
    out: dict[str, Figure] = {}
    k = AXES.index(tune.axis)
    unit = output_unit(tune.axis, config)
    relay, run = tune.relay, tune.ultimate
    if tune.relay_record is not None and relay is not None and run is not None:
        t, e, u, _ = tune.relay_record
        out[f"relay_{tune.axis}.png"] = relay_figure(
            t, e, u, ku=run.ku, tu_s=run.tu_s, hysteresis=relay.hysteresis, axis=tune.axis,
            source=run.source, ku_describing=relay.ku, tu_describing_s=relay.tu_s,
            output_unit=unit, cycles_s=(relay.t_start_s, relay.t_end_s),
        )  # fmt: skip
    for f in [*tune.rules.values(), tune.default]:
        title = (
            f"{tune.axis} step, {f.name}: {_origin_text(tune, f.name, unit)}\n"
            f"{_gains_text(f.gains, unit)}"
        )
        out[f"step_{tune.axis}_{f.name}.png"] = tune_step_figure(
            f.t_s, f.position_m, f.setpoint_m, f.output_t_s, f.output, axis=k, title=title,
            phase=f.phase if len(f.phase) == len(f.t_s) else None, output_unit=unit,
            measured="true position" if sim else "estimate",
        )  # fmt: skip
    return out


def save_gains(path: Path, gains: dict[str, PidGains]) -> Path:
    """Write tuned gains into a config file's ``control:`` section, keeping everything else.

    The file is created if missing; ``control.AXIS.kp/ki/kd`` are set (other fields of the
    section are kept) and the file is written atomically, then read back and validated.

    Parameters
    ----------
    path : Path
        The arena YAML.
    gains : dict of str to PidGains
        Per axis.

    Raises
    ------
    InputError
        The file exists but is not a YAML mapping, or the result does not validate.
    """
    data: dict[str, Any] = {}
    if path.exists():
        loaded = read_yaml(path, "--save file")
        if loaded is not None and not isinstance(loaded, dict):
            raise InputError(f"--save {path}: the top level must be a mapping of sections")
        data = loaded or {}
    control = dict(data.get("control") or {})
    for axis, g in gains.items():
        section = dict(control.get(axis) or {})
        section.update({"kp": float(g.kp), "ki": float(g.ki), "kd": float(g.kd)})
        control[axis] = section
    data["control"] = control
    write_atomic(path, yaml.safe_dump(data, sort_keys=False))
    load_arena(path)
    return path

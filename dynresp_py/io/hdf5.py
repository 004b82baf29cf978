"""HDF5 result files (the layout: ``docs/results.md``), written atomically.

Every writer goes through :func:`dynresp_py.fileio.atomic_h5` (a temporary file renamed
into place when complete), so a failed run never leaves a partial file at the output path.

Layer 6 (tests/test_layers.py): imported within ``io`` and by the package root and the layers above.
"""

from __future__ import annotations

import os
from typing import Any

import h5py
import numpy as np

from .. import __version__
from ..fileio import atomic_h5


def _attr(v: Any) -> Any:
    """An HDF5 attribute value: numbers and text as they are, anything else as its text."""
    if isinstance(v, bool | int | float | str | np.floating | np.integer):
        return v
    return str(v)


def write_result(res: Any, path: str | os.PathLike[str]) -> None:
    """The ``dynresp run`` result file."""
    with atomic_h5(path) as f:
        f.create_dataset("time", data=res.time)
        g = f.create_group("signals")
        for name, s in res.signals.items():
            g.create_dataset(name.upper(), data=s)
        f.create_group("modal").create_dataset("xi", data=res.xi)
        o = f.create_group("outputs")
        for name, s in res.outputs.items():
            o.create_dataset(name, data=s)
        lp = f.create_group("loops")
        for name, (x, y) in res.loops.items():
            gg = lp.create_group(name)
            gg.create_dataset("x", data=x)
            gg.create_dataset("y", data=y)
            if name in res.loop_signals:
                gg.attrs["x_signal"], gg.attrs["y_signal"] = res.loop_signals[name]
        f.attrs["velocity"] = res.velocity
        f.attrs["density"] = res.density
        f.attrs["dt"] = res.dt
        f.attrs["status"] = res.status
        f.attrs["version"] = __version__
        f.attrs["deck"] = str(res.deck)
        f.attrs["zone_end"] = res.zone_end
        f.attrs["sensors"] = ",".join(res.sensors)
        f.attrs["status_reason"] = str(getattr(res, "status_reason", "") or res.diagnostics.get("status_reasoning", ""))
        env = getattr(res, "envelope", {}) or {}
        zn = [e.get("zone_needed", np.nan) for e in env.values() if e.get("status") == "undecided"]
        if res.status == "undecided" and zn:
            f.attrs["zone_needed"] = float(np.nanmax(zn))
        stop = int(getattr(res, "stop_index", -1))
        if stop >= 0:
            f.attrs["stop_time"] = float(res.time[stop])
            f.attrs["stop_index"] = stop
            mask = np.zeros(res.time.size, dtype=bool)
            mask[stop:] = True
            f.create_dataset("stopped", data=mask)
        if env:
            eg = f.create_group("envelope")
            for name, e in env.items():
                gg = eg.create_group(name.upper())
                for k in ("status", "sigma", "sigma_err", "cycles", "amplitude", "frequency", "zone_needed",
                          "rest", "reason"):
                    if k in e:
                        gg.attrs[k] = _attr(e[k])
                tf = e.get("t_fit", (np.nan, np.nan))
                gg.attrs["t_fit_start"], gg.attrs["t_fit_end"] = float(tf[0]), float(tf[1])
        if res.overrides:
            f.attrs["overrides"] = ";".join(f"{k}={v}" for k, v in res.overrides.items())
        d = f.create_group("diagnostics")
        for k, v in res.diagnostics.items():
            d.attrs[k] = _attr(v)
        d.attrs["warnings"] = "\n".join(res.warnings)
        if res.static:
            s = f.create_group("static")
            for k, v in res.static.items():
                s.attrs[k] = v


def read_result(path: str | os.PathLike[str]) -> Any:
    """Read a ``dynresp run`` result file back into a :class:`~dynresp_py.result.Result`."""
    from ..result import Result

    with h5py.File(path, "r") as f:
        diag = dict(f["diagnostics"].attrs)
        warnings = [w for w in str(diag.pop("warnings", "")).split("\n") if w]
        sensors = [s for s in str(f.attrs.get("sensors", "")).split(",") if s]
        return Result(
            time=f["time"][()],
            signals={k: v[()] for k, v in f["signals"].items()},
            xi=f["modal/xi"][()],
            outputs={k: v[()] for k, v in f["outputs"].items()},
            loops={k: (v["x"][()], v["y"][()]) for k, v in f["loops"].items()},
            status=str(f.attrs["status"]),
            diagnostics=diag,
            velocity=float(f.attrs["velocity"]),
            density=float(f.attrs["density"]),
            dt=float(f.attrs["dt"]),
            deck=str(f.attrs["deck"]),
            warnings=warnings,
            sensors=sensors,
            zone_end=float(f.attrs.get("zone_end", np.inf)),
            static=dict(f["static"].attrs) if "static" in f else {},
            loop_signals={k: (str(v.attrs.get("x_signal", "x")), str(v.attrs.get("y_signal", "y")))
                          for k, v in f["loops"].items()},
            envelope={k: {a: (str(x) if isinstance(x, str | bytes) else float(x)) for a, x in v.attrs.items()}
                      for k, v in f["envelope"].items()} if "envelope" in f else {},
            status_reason=str(f.attrs.get("status_reason", "")),
            stop_index=int(f.attrs.get("stop_index", -1)),
        )

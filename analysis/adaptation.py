"""An adaptation's log (`evowalk adapt --out ADAPT.h5`): its trials, the map it adapted with and
the model's predictions; and its picture: each trial's fitness against the model's prediction,
and the map as a nested grid with the trials on it."""

import tomllib
from dataclasses import dataclass
from pathlib import Path

from .dependencies import missing_modules

try:
    import h5py
    import numpy as np
except ImportError as error:
    raise missing_modules(__name__, error) from None

from .errors import AnalysisError
from .load import _text
from .plot import draw_nested, nested_grid

SCHEMA = "evowalk-adapt"
SCHEMA_VERSION = 1


@dataclass
class Adaptation:
    """One adaptation. Trials are indexed from 0; map arrays by the map's filled cells (rows), in
    cell order; model_mean and model_sd are (trial, row), the model after each trial (ite only,
    else None)."""

    path: Path
    method: str
    stop: str
    settings: dict  # length, variance, noise, kappa, alpha, max_trials, seed, ga_population
    job: dict  # the damaged walker's job, resolved
    damage: dict  # its [damage] table
    map_path: str
    descriptors: list
    lower: np.ndarray
    upper: np.ndarray
    map_cell: np.ndarray  # (row,) the archive cell of each filled cell
    map_descriptors: np.ndarray  # (row, descriptor)
    map_fitness: np.ndarray  # (row,)
    trials: dict  # name -> (trial,) array: fitness, map_row, cell, predicted_mean, ..., metrics
    model_mean: np.ndarray = None
    model_sd: np.ndarray = None

    @property
    def count(self):
        return len(self.trials["fitness"])

    @property
    def best_trial(self):
        """The trial of highest fitness (the first of equals)."""
        return int(np.argmax(self.trials["fitness"]))

    def best_so_far(self):
        return np.maximum.accumulate(self.trials["fitness"])

    def damage_text(self):
        d = self.damage
        kind = d.get("kind", "none")
        if kind == "none":
            return "none"
        text = f"{kind} of the {d.get('leg', 'front_left')} leg"
        if kind in ("locked", "weak"):
            text += f", {d.get('joint', 'elbow')}"
        if kind == "locked":
            text += f" at {d.get('angle', 0):g} deg"
        if kind in ("weak", "short"):
            text += f", fraction {d.get('fraction', 0.5):g}"
        return text


def is_adaptation_log(path):
    """Whether `path` is an HDF5 file of the adaptation log's schema (for commands that take a
    run log or an adaptation's)."""
    path = Path(path)
    if not path.is_file() or not h5py.is_hdf5(path):
        return False
    try:
        with h5py.File(path, "r") as f:
            schema = f.attrs.get("schema")
    except OSError:  # a live run log, which only a SWMR reader opens: never an adaptation's
        return False
    return (schema.decode() if isinstance(schema, bytes) else schema) == SCHEMA


def load_adaptation(path):
    """Reads an adaptation's log; AnalysisError naming the file if it is not one this reads."""
    path = Path(path)
    if not path.exists():
        raise AnalysisError(f"{path}: no such file")
    if not h5py.is_hdf5(path):
        raise AnalysisError(f"{path}: not an HDF5 file, expected an evowalk adaptation log")
    try:
        with h5py.File(path, "r") as f:
            return _read(path, f)
    except (KeyError, ValueError, tomllib.TOMLDecodeError) as error:
        raise AnalysisError(f"{path}: not a readable adaptation log ({error})") from None


def _read(path, f):
    """load_adaptation's reading of the open file `f`, each dataset's shape checked."""
    schema = _text(f.attrs.get("schema", ""))
    if schema != SCHEMA:
        raise AnalysisError(f"{path}: not an evowalk adaptation log (schema {schema!r})")
    version = int(f.attrs["schema_version"])
    if version != SCHEMA_VERSION:
        raise AnalysisError(f"{path}: schema_version {version}, this analysis reads "
                            f"{SCHEMA_VERSION}")  # fmt: skip
    settings = {k: float(f.attrs[k]) for k in ("length", "variance", "noise", "kappa", "alpha")}
    settings.update({k: int(f.attrs[k]) for k in ("max_trials", "seed", "ga_population")})
    bad = [k for k in ("length", "variance", "noise") if not settings[k] > 0]
    bad += [k for k in ("max_trials",) if settings[k] < 1]
    if bad or not 0 < settings["alpha"] <= 1 or not settings["kappa"] >= 0:
        raise AnalysisError(f"{path}: the settings {settings} are out of range")
    job = tomllib.loads(_text(f["job"][()]))
    cells, d = f["map/cell"].shape[0], f["map/descriptor_name"].shape[0]
    k = f["genome/name"].shape[0]
    t = f["trial/fitness"].shape[0]
    expected = {"map/descriptors": (cells, d), "map/fitness": (cells,), "map/genome": (cells, k),
                "map/lower": (d,), "map/upper": (d,), "trial/genome": (t, k)}  # fmt: skip
    expected.update({f"trial/{name}": (t,) for name in f["trial"] if name != "genome"})
    if "model" in f or "model/mean" in f:
        expected.update({"model/mean": (t, cells), "model/sd": (t, cells)})
    for name, shape in expected.items():
        if name not in f or f[name].shape != shape:
            found = f[name].shape if name in f else "missing"
            raise AnalysisError(f"{path}: {name}: shape {found}, expected {shape}")
    if cells < 1 or d < 1 or t < 1:
        raise AnalysisError(f"{path}: {cells} elites, {d} descriptors and {t} trials: an "
                            "adaptation has at least one of each")  # fmt: skip
    trials = {name: f[f"trial/{name}"][()] for name in f["trial"]}
    if np.any((trials["map_row"] < -1) | (trials["map_row"] >= cells)):
        raise AnalysisError(f"{path}: trial/map_row holds a row outside -1 to {cells - 1}")
    return Adaptation(
        path=path, method=_text(f.attrs["method"]), stop=_text(f.attrs["stop"]),
        settings=settings, job=job, damage=job.get("damage", {}), map_path=_text(f.attrs["map"]),
        descriptors=[_text(n) for n in f["map/descriptor_name"][()]],
        lower=f["map/lower"][()], upper=f["map/upper"][()], map_cell=f["map/cell"][()],
        map_descriptors=f["map/descriptors"][()], map_fitness=f["map/fitness"][()],
        trials=trials,
        model_mean=f["model/mean"][()] if "model" in f else None,
        model_sd=f["model/sd"][()] if "model" in f else None,
    )  # fmt: skip


def adaptation_figure(a, figure):
    """Left: each trial's fitness on the damaged walker, the best so far, and (ite) the model's
    prediction before the trial with its sd and alpha x the best prediction after it. Right: the
    map (4 descriptors: the nested grid; else the first two) coloured by the model's mean after
    the last trial (ite) or by the map's fitness, the trials numbered on it."""
    left, right = figure.subplots(1, 2, width_ratios=(1, 1.15))
    t = np.arange(a.count)
    fitness = a.trials["fitness"]
    left.plot(t, fitness, "o", color="C0", label="trial on the damaged walker")
    left.step(t, a.best_so_far(), where="post", color="C0", alpha=0.6, label="best so far")
    if a.method == "ite":
        mean, sd = a.trials["predicted_mean"], a.trials["predicted_sd"]
        left.errorbar(t, mean, yerr=sd, fmt="s", color="C1", markersize=4, capsize=2,
                      label="predicted before the trial (mean, sd)")  # fmt: skip
        left.plot(t, a.settings["alpha"] * a.trials["best_prediction"], "--", color="C3",
                  label=f"alpha = {a.settings['alpha']:g} x the best prediction after it")  # fmt: skip
    left.axhline(np.max(a.map_fitness), color="0.5", linestyle=":",
                 label="the map's best, intact")  # fmt: skip
    left.set_xlabel("trial")
    left.set_ylabel("fitness")
    left.set_xticks(t if a.count <= 25 else t[:: max(1, a.count // 20)])
    left.legend(fontsize="small", loc="best")
    best = a.best_trial
    left.set_title(f"{a.method}: {a.count} trials ({a.stop}), best trial {best}: "
                   f"{fitness[best]:.3f}\n{a.damage_text()}", fontsize="medium")  # fmt: skip
    values = a.model_mean[-1] if a.model_mean is not None else a.map_fitness
    label = "the model's mean after the last trial" if a.model_mean is not None else "map fitness"
    tried = a.trials["map_row"]
    tried = tried[tried >= 0]
    if len(a.descriptors) == 4:
        image, rows, cols = nested_grid(a.map_descriptors, values, a.lower, a.upper)
        draw_nested(right, a.descriptors, image, label=label)
        xs, ys = cols[tried] + 0.5, rows[tried] + 0.5
    else:
        y = a.map_descriptors[:, 1] if len(a.descriptors) > 1 else np.zeros(len(values))
        shown = right.scatter(a.map_descriptors[:, 0], y, c=values, s=8, cmap="viridis")
        right.figure.colorbar(shown, ax=right, pad=0.02).set_label(label)
        right.set_xlabel(a.descriptors[0])
        if len(a.descriptors) > 1:
            right.set_ylabel(a.descriptors[1])
        xs, ys = a.map_descriptors[tried, 0], y[tried]
    right.plot(xs, ys, "-", color="red", linewidth=0.8, alpha=0.7)
    for k, (x, y0) in enumerate(zip(xs, ys)):
        right.annotate(str(k), (x, y0), color="red", fontsize=8, ha="center", va="center",
                       fontweight="bold")  # fmt: skip
    right.set_title(f"the map ({len(a.map_fitness)} elites); red: the trials in order",
                    fontsize="medium")  # fmt: skip
    return figure


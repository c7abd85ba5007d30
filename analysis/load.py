"""Reading a run log (run.h5), finished or still being written, into arrays with named axes."""

import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from .dependencies import missing_modules

try:
    import h5py
    import numpy as np
except ImportError as error:
    raise missing_modules(__name__, error) from None

from .errors import AnalysisError
from .lock import Writer, writer_alive

SCHEMA = "evowalk-run"
ORIGIN_MIGRANT = 3  # population/origin of an immigrant
SCHEMA_VERSION = 3  # the newest this analysis reads (3 added algorithm/)
# Version 2 added the scenario/ group, present when every evaluation runs several scenarios.
OLDEST_SCHEMA_VERSION = 1

GENERATION, ISLAND, INDIVIDUAL = "generation", "island", "individual"
GENE, PARENT = "gene", "parent"
POPULATION_AXES = (GENERATION, ISLAND, INDIVIDUAL)
SCENARIO = "scenario"
SCENARIO_AXES = POPULATION_AXES + (SCENARIO,)
# The per-scenario datasets that describe a scenario, not an individual in it.
_SCENARIO_SETTINGS = ("seed", "friction_scale", "mass_scale")

MIGRATION_COLUMNS = (
    ("generation", np.int64),
    ("source_island", np.int64),
    ("source_index", np.int64),
    ("target_island", np.int64),
    ("target_index", np.int64),
    ("fitness", np.float64),
)

# The population/ datasets that are not per-individual metrics.
_NOT_METRICS = ("genome", "fitness", "origin", "parents")

# Axes of the generation/ datasets the log holds.
GENERATION_DATASETS = {
    "best_fitness": (GENERATION,),
    "island_best": (GENERATION, ISLAND),
    "island_mean": (GENERATION, ISLAND),
    "evaluations": (GENERATION,),
    "wall_seconds": (GENERATION,),
    "evaluation_seconds": (GENERATION,),
}


@dataclass(frozen=True)
class NamedArray:
    """A numpy array with a name for each axis, e.g. ("generation", "island", "individual")."""

    values: np.ndarray
    dims: tuple

    def __post_init__(self):
        if len(self.dims) != self.values.ndim:
            raise ValueError(f"{len(self.dims)} axis names for an array of {self.values.ndim} axes")

    def __array__(self, dtype=None):
        return self.values if dtype is None else self.values.astype(dtype)

    @property
    def shape(self):
        return self.values.shape

    def axis(self, name):
        """The position of the axis called `name`."""
        if name not in self.dims:
            raise ValueError(f"no axis {name!r}; the axes are {', '.join(self.dims)}")
        return self.dims.index(name)

    def sel(self, **indices):
        """Indexes axes by name, e.g. sel(generation=-1, island=0); an integer drops its axis."""
        key = [slice(None)] * len(self.dims)
        for name, index in indices.items():
            key[self.axis(name)] = index
        dims = tuple(d for d, k in zip(self.dims, key) if not isinstance(k, (int, np.integer)))
        return NamedArray(self.values[tuple(key)], dims)


@dataclass
class Run:
    """A run log: header, job, provenance and every complete generation (nothing beyond)."""

    path: Path
    schema_version: int
    evowalk_version: str
    git_commit: str
    seed: int
    islands: int
    population: int  # individuals per island
    scenarios: int  # scenarios per evaluation (1 in logs of schema version 1)
    status: str  # running, complete, stopped or failed
    generations: int  # complete generations: the length of every generation axis
    job_text: str  # the resolved job, TOML
    job: dict
    provenance: dict
    gene_names: list
    gene_units: list
    lower: np.ndarray  # [gene]
    upper: np.ndarray  # [gene]
    generation: dict  # generation/<name> as NamedArray: best_fitness, island_best, ...
    migrations: np.ndarray  # one record per migrant, fields MIGRATION_COLUMNS
    origin_names: list  # origin code -> name: random, elite, offspring, migrant
    termination_names: list  # termination code -> name
    units: dict = field(default_factory=dict)  # metric -> unit
    # Per individual; None when loaded with population=False.
    genome: NamedArray | None = None  # [generation, island, individual, gene]
    fitness: NamedArray | None = None  # [generation, island, individual]
    metrics: dict | None = None  # population/<metric> [generation, island, individual]
    origin: NamedArray | None = None  # codes into origin_names
    parents: NamedArray | None = None  # [generation, island, individual, parent]: rows or -1
    # With several scenarios: scenario/<metric> [generation, island, individual, scenario], the
    # fitness among them; and scenario/seed, friction_scale, mass_scale [generation, scenario].
    # With one, the population's own metrics with a scenario axis of length 1, and no settings.
    scenario_metrics: dict | None = None
    scenario_settings: dict | None = None
    # The process writing the log when it was read (writer_alive), None if there was none.
    writer: Writer | None = None

    @property
    def interrupted(self):
        """The log says running, but no process was writing it: the writer was killed."""
        return self.status == "running" and self.writer is None

    @property
    def name(self):
        return self.job["run"]["name"]

    @property
    def fitness_threshold(self):
        return float(self.job["run"]["fitness_threshold"])

    @property
    def max_generations(self):
        return int(self.job["run"]["generations"])


def load_run(path, population=True):
    """Reads a run log; with population=False, only its header and generation/ datasets."""
    with RunLog(path) as log:
        return log.read(population)


class RunLog:
    """An open run log, finished or still being written (SWMR): read() sees what is complete."""

    def __init__(self, path):
        self.path = Path(path)
        self._file = _open_hdf5(self.path)
        try:
            self._check_schema()
        except BaseException:
            self._file.close()
            raise

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        self._file.close()

    def refresh(self):
        """The status and the number of complete generations now, as (status, generations)."""
        # Status first: a run that reads as finished has logged its last generation already.
        status = _text(self._read("status"))
        generations = int(self._read("generations_completed"))
        if generations < 0:
            raise AnalysisError(f"{self.path}: generations_completed is negative ({generations})")
        return status, generations

    def writer(self):
        """The process writing the log now (see lock.writer_alive), or None."""
        return writer_alive(self.path)

    def read(self, population=True):
        """Everything the log holds about its complete generations."""
        # The writer first: a writer that ends cleanly marks the log before it drops its lock.
        writer = self.writer()
        status, n = self.refresh()
        attrs = self._file.attrs
        islands, individuals = int(attrs["islands"]), int(attrs["population"])
        job_text = _text(self._read("job"))
        try:
            job = tomllib.loads(job_text)
            provenance = json.loads(_text(self._read("provenance")))
        except (tomllib.TOMLDecodeError, json.JSONDecodeError) as error:
            raise AnalysisError(f"{self.path}: unreadable job or provenance ({error})") from None
        generation = {}
        for name, dims in GENERATION_DATASETS.items():
            row = (islands,) * (len(dims) - 1)
            generation[name] = NamedArray(self._read(f"generation/{name}", n, row), dims)
        names = self._strings("genome/name")
        # genome/unit is not part of the contract (DESIGN.md): an older writer may lack it.
        units = self._strings("genome/unit") if "genome/unit" in self._file else [""] * len(names)
        run = Run(
            path=self.path,
            schema_version=int(attrs["schema_version"]),
            evowalk_version=_text(attrs.get("evowalk_version", "")),
            git_commit=_text(attrs.get("git_commit", "")),
            seed=int(attrs.get("seed", 0)),
            islands=islands,
            population=individuals,
            scenarios=int(attrs.get("scenarios", 1)),
            status=status,
            generations=n,
            job_text=job_text,
            job=job,
            provenance=provenance,
            gene_names=names,
            gene_units=units,
            lower=self._read("genome/lower"),
            upper=self._read("genome/upper"),
            generation=generation,
            migrations=self._migrations(n, (islands, individuals)),
            origin_names=self._names("population/origin"),
            termination_names=self._names("population/termination"),
            writer=writer,
        )
        if population:
            self._read_population(run)
        return run

    def _read_population(self, run):
        n, row = run.generations, (run.islands, run.population)
        run.genome = NamedArray(
            self._read("population/genome", n, row + (len(run.gene_names),)),
            POPULATION_AXES + (GENE,),
        )
        run.fitness = NamedArray(self._read("population/fitness", n, row), POPULATION_AXES)
        run.origin = NamedArray(self._read("population/origin", n, row), POPULATION_AXES)
        run.parents = NamedArray(
            self._read("population/parents", n, row + (2,)), POPULATION_AXES + (PARENT,)
        )
        run.metrics = {}
        # Names only: HDF5 refuses to refresh a dataset that is open twice.
        for name in [k for k in self._dataset("population") if k not in _NOT_METRICS]:
            values = self._read(f"population/{name}", n, row)
            run.metrics[name] = NamedArray(values, POPULATION_AXES)
            unit = self._dataset(f"population/{name}").attrs.get("unit")
            if unit is not None:
                run.units[name] = _text(unit)
        run.scenario_metrics, run.scenario_settings = {}, {}
        if run.scenarios == 1:
            for name, values in [("fitness", run.fitness)] + list(run.metrics.items()):
                run.scenario_metrics[name] = NamedArray(values.values[..., None], SCENARIO_AXES)
            return
        k = run.scenarios
        for name in [m for m in self._dataset("scenario") if m not in _SCENARIO_SETTINGS]:
            values = self._read(f"scenario/{name}", n, row + (k,))
            run.scenario_metrics[name] = NamedArray(values, SCENARIO_AXES)
        for name in _SCENARIO_SETTINGS:
            run.scenario_settings[name] = NamedArray(
                self._read(f"scenario/{name}", n, (k,)), (GENERATION, SCENARIO)
            )

    def _migrations(self, n, row):
        columns = {name: self._read(f"migration/{name}") for name, _ in MIGRATION_COLUMNS}
        # One row per immigrant (origin 3) of the complete generations, in generation order; the
        # rows after them belong to a generation still being written, or cut short (a full
        # disk), and may hold anything.
        rows = int(np.count_nonzero(self._read("population/origin", n, row) == ORIGIN_MIGRANT))
        if min(len(c) for c in columns.values()) < rows:
            raise AnalysisError(f"{self.path}: migration/ has fewer rows than immigrants: damaged")
        table = np.zeros(rows, dtype=list(MIGRATION_COLUMNS))
        for name, _ in MIGRATION_COLUMNS:
            table[name] = columns[name][:rows]
        return table

    def _check_schema(self):
        attrs = self._file.attrs
        if "schema" not in attrs:
            raise AnalysisError(f"{self.path}: not an evowalk run log (no schema attribute)")
        schema = _text(attrs["schema"])
        if schema != SCHEMA:
            raise AnalysisError(
                f'{self.path}: not an evowalk run log (schema is "{schema}", expected "{SCHEMA}")'
            )
        if "schema_version" not in attrs:
            raise AnalysisError(f"{self.path}: no schema_version attribute")
        version = int(attrs["schema_version"])
        if not OLDEST_SCHEMA_VERSION <= version <= SCHEMA_VERSION:
            raise AnalysisError(
                f"{self.path}: unsupported schema_version {version} "
                f"(this analysis reads {OLDEST_SCHEMA_VERSION} to {SCHEMA_VERSION})"
            )
        for name in ("islands", "population"):
            if name not in attrs or int(attrs[name]) < 1:
                raise AnalysisError(f"{self.path}: attribute {name} is not a positive count")

    def _dataset(self, name):
        try:
            return self._file[name]
        except KeyError:
            raise AnalysisError(f"{self.path}: no {name}: not a complete run log") from None

    def _read(self, name, generations=None, row=None):
        """A dataset as it is now; with `generations`, its first rows, checking the shape."""
        dataset = self._dataset(name)
        try:
            dataset.refresh()
            if generations is None:
                return dataset[()]
            if dataset.shape[1:] != tuple(row) or dataset.shape[0] < generations:
                expected = ", ".join([f"{generations} or more", *map(str, row)])
                raise AnalysisError(
                    f"{self.path}: {name} has shape {dataset.shape}, expected ({expected})"
                )
            return dataset[:generations]
        except OSError as error:
            raise AnalysisError(f"{self.path}: cannot read {name} ({error})") from None

    def _strings(self, name):
        return [_text(v) for v in self._read(name)]

    def _names(self, name):
        return [_text(v) for v in self._dataset(name).attrs.get("names", [])]


def _open_hdf5(path):
    if not path.exists():
        raise AnalysisError(f"{path}: no such file")
    if path.is_dir():
        raise AnalysisError(f"{path}: is a directory, expected a run log (run.h5)")
    if not h5py.is_hdf5(path):
        raise AnalysisError(f"{path}: not an HDF5 file, expected an evowalk run log")
    try:
        return h5py.File(path, "r", libver="latest", swmr=True)
    except OSError as error:
        raise AnalysisError(f"{path}: cannot open ({error})") from None


def _text(value):
    """A string stored by HDF5 (str, bytes or a 0-d array of either), without NUL padding."""
    if isinstance(value, np.ndarray):
        value = value[()]
    if isinstance(value, bytes):
        value = value.decode("utf-8", errors="replace")
    return str(value).rstrip("\0")

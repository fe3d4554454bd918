"""Result grids and optimisation outcomes as Python objects (NumPy arrays, pandas frames)."""

import math

import numpy as np

from . import _core

_PANDAS_HINT = ("to_pandas() needs pandas: install Debian's python3-pandas "
                "(apt-get install python3-pandas), or pandas into this interpreter")


def _metric_array(points, name):
    return np.array([p["metrics"].get(name, math.nan) for p in points], dtype=float)


class Grid:
    """The result grid of a sweep: one entry per point, in the study's order.

    Attributes
    ----------
    points : list of dict
        One dict per point evaluated: ``{"index", "parameters", "status", "message"?,
        "metrics"}``. ``index`` is the point's number in the study, ``parameters`` every
        parameter (interface units: degrees for angles), ``metrics`` the metrics computed
        (a metric that was not computed is absent).
    varying : list of str
        The parameters that vary between points (axes, then links), the columns of
        :meth:`to_records` and :meth:`to_pandas` after ``index``. A polar axis is the
        column ``polar``: the file as the study writes it, empty for the built-in laws.
    study : dict
        The study as the engine read it.
    summary : dict
        ``{"points", "converged", "failed", "seconds"}``: points in the study, valid and
        failed results among those evaluated, wall time.
    complete : bool
        True when every point of the study has a result (False for the partial grid a
        KeyboardInterrupt carries).
    document : dict
        The whole grid as ``kite sweep`` writes it (docs/formats.md, "Result grid").

    ``len(grid)``, iteration and indexing go over :attr:`points`.
    """

    def __init__(self, document, indices, varying, total, complete):
        self.document = document
        self.study = document["study"]
        self.summary = document["summary"]
        self.varying = list(varying)
        self.total = total
        self.complete = complete
        self.points = []
        for i, p in zip(indices, document["points"]):
            q = {"index": i}
            q.update(p)
            self.points.append(q)

    def __len__(self):
        return len(self.points)

    def __iter__(self):
        return iter(self.points)

    def __getitem__(self, i):
        return self.points[i]

    def __repr__(self):
        s = self.summary
        state = "" if self.complete else f", partial: {len(self.points)} of {self.total}"
        return (f"<kitepower.Grid {self.study.get('name', '')!r}: {len(self.points)} points, "
                f"{s['converged']} valid, {s['failed']} failed{state}>")

    def metric(self, name):
        """One metric over the points as a float array, NaN where it is absent."""
        return _metric_array(self.points, name)

    def parameter(self, name):
        """One parameter over the points as a float array (interface units)."""
        return np.array([p["parameters"][name] for p in self.points], dtype=float)

    @property
    def ok(self):
        """Boolean array: True where the point's result is valid (converged or completed)."""
        return np.array([p["status"] in ("converged", "completed") for p in self.points], dtype=bool)

    def columns(self):
        """The column names of :meth:`to_records`: index, the varying parameters, status,
        every metric (the order of the grid's CSV), message."""
        return ["index"] + self.varying + ["status"] + list(_core.metric_names()) + ["message"]

    def to_records(self):
        """The grid as a NumPy structured array, one record per point, with the columns of
        the grid's CSV: ``index`` (int), each varying parameter (float; a polar axis's file, str),
        ``status`` (str),
        every metric (float, NaN when absent) and ``message`` (str, empty when none)."""
        metrics = list(_core.metric_names())
        width = max([len(p["status"]) for p in self.points] + [1])
        mwidth = max([len(p.get("message", "")) for p in self.points] + [1])
        pwidth = max([len(p.get("polar") or "") for p in self.points] + [1])

        def column(v):
            return (v, f"U{pwidth}") if v == "polar" else (v, np.float64)

        def value(p, v):
            return (p.get("polar") or "") if v == "polar" else p["parameters"][v]

        dtype = ([("index", np.int64)] + [column(v) for v in self.varying] + [("status", f"U{width}")] +
                 [(m, np.float64) for m in metrics] + [("message", f"U{mwidth}")])
        rows = []
        for p in self.points:
            rows.append(tuple([p["index"]] + [value(p, v) for v in self.varying] + [p["status"]] +
                              [p["metrics"].get(m, math.nan) for m in metrics] + [p.get("message", "")]))
        return np.rec.fromrecords(rows, dtype=dtype) if rows else np.recarray((0,), dtype=dtype)

    def to_pandas(self):
        """The grid as a pandas DataFrame with the columns of :meth:`to_records`, indexed by
        the point's index. Raises ImportError, saying how to install pandas, without it."""
        try:
            import pandas
        except ImportError as e:
            raise ImportError(_PANDAS_HINT) from e
        frame = pandas.DataFrame.from_records(self.to_records())
        return frame.set_index("index")


class OptimizeResult:
    """The outcome of an optimisation (``kite optimize``'s document, and arrays of it).

    Attributes
    ----------
    success : bool
        True when a feasible design was found.
    best : dict or None
        The best feasible design's parameters (every parameter), None when none was found.
    x : dict or None
        The decision variables of the best design, by name.
    objective : float or None
        Its objective (``cp`` or ``power_W``).
    metrics : dict
        Its metrics (empty when none was found).
    margins : dict
        Each constraint's signed distance to its bound in the metric's units (>= 0 when
        met), by the constraint's text.
    result : str
        NLopt's result code of the phase that found the best, e.g. ``"XTOL_REACHED"``.
    nfev : int
        Evaluations made.
    history : dict of numpy.ndarray
        Every evaluation in order (global phase, then each local start): one float array
        per variable, ``objective`` (NaN when the evaluation failed), ``feasible`` (bool),
        ``violation`` (constraint excess in scale units, 0 when feasible or failed),
        ``status``, ``phase`` (str arrays) and ``start`` (int).
    baseline : dict
        The evaluation of the study's base design.
    document : dict
        The whole outcome as ``kite optimize`` writes it (docs/formats.md).
    steps : list of OptimizeResult
        For a study with a continuation: one outcome per value, with ``value`` set;
        the attributes above are then those of the last step.
    """

    def __init__(self, document, variables, continuation=""):
        self.document = document
        self.variables = list(variables)
        self.continuation = continuation or None
        self.value = None
        if continuation:
            self.steps = []
            for step in document["steps"]:
                r = OptimizeResult(step, variables)
                r.value = step[continuation]
                self.steps.append(r)
            last = self.steps[-1]
            for k in ("success", "best", "x", "objective", "metrics", "margins", "result", "history", "baseline"):
                setattr(self, k, getattr(last, k))
            self.nfev = document["evaluations"]
            return
        self.steps = [self]
        b = document["best"]
        self.success = b is not None
        self.best = b["parameters"] if b else None
        self.x = b["variables"] if b else None
        self.objective = b["objective"] if b else None
        self.metrics = b["metrics"] if b else {}
        self.margins = {c["constraint"]: c.get("margin") for c in b["constraints"]} if b else {}
        self.result = document["result"]
        self.nfev = document["evaluations"]
        self.baseline = document["baseline"]
        hist = document["history"]
        h = {name: np.array([e["parameters"][name] for e in hist], dtype=float) for name in self.variables}
        h["objective"] = np.array([math.nan if e["objective"] is None else e["objective"] for e in hist], dtype=float)
        h["feasible"] = np.array([e["feasible"] for e in hist], dtype=bool)
        h["violation"] = np.array([e.get("violation", 0.0) for e in hist], dtype=float)
        h["status"] = np.array([e["status"] for e in hist], dtype=str)
        h["phase"] = np.array([e["phase"] for e in hist], dtype=str)
        h["start"] = np.array([e.get("start", 0) for e in hist], dtype=np.int64)
        self.history = h

    def __repr__(self):
        if self.continuation:
            return f"<kitepower.OptimizeResult: {len(self.steps)} steps over {self.continuation}, {self.nfev} evaluations>"
        if not self.success:
            return f"<kitepower.OptimizeResult: no feasible design ({self.nfev} evaluations, {self.result})>"
        return (f"<kitepower.OptimizeResult: objective {self.objective:.6g} at {self.x} "
                f"({self.nfev} evaluations, {self.result})>")

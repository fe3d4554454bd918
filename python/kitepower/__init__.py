"""kitepower: the kite-powered rocking-arm system of Olinger and Goela (2010) from Python.

Simulate one design, sweep grids of designs in parallel and optimise designs with the
same engine, and the same numbers, as the ``kite`` program.

    >>> import kitepower as kp
    >>> r = kp.simulate(V0=7, WLOAD=120)            # the baseline with two changes
    >>> r.status, r.metrics["cp"]
    >>> g = kp.sweep_grid(axes={"WLOAD": np.linspace(20, 200, 37), "V0": [5, 6, 7]})
    >>> g.to_pandas()                                # needs pandas
    >>> kp.optimize("studies/optimize/best_load.json").x

Functions: :func:`parameters`, :func:`baseline`, :func:`simulate`, :func:`sweep`,
:func:`sweep_grid`, :func:`optimize`. Classes: :class:`SimulationResult`,
:class:`Grid`, :class:`OptimizeResult`, and :class:`InputError` for bad input.
Parameters are named as in ``kite params`` (the paper's Table 2 symbols), in the units
it lists: angles in degrees. docs/python.md has the whole API.
"""

import collections
import json
import numbers
import os

import numpy as np

from . import _core
from ._grid import Grid, OptimizeResult

__all__ = ["InputError", "Parameter", "SimulationResult", "Grid", "OptimizeResult", "parameters", "baseline",
           "metric_names", "methods", "statuses", "simulate", "sweep", "sweep_grid", "optimize", "__version__"]

__version__ = _core.__version__

InputError = _core.InputError
InputError.__module__ = "kitepower"
InputError.__qualname__ = "InputError"
InputError.__doc__ = """Bad input, a subclass of ValueError.

Raised for an unknown parameter, metric or method name, a value out of range, a
malformed study or an unusable output path, before any work is done. ``str(e)`` is the
one line the ``kite`` program prints for the same mistake: where it came from, the name,
the value, what is allowed and, for a misspelt name, the close matches
("simulate: unknown parameter 'WLAOD'; did you mean 'WLOAD'? ('kite params' lists them all)").
A run that fails (no oscillation, a kite on the ground) is not an error: it is a status
on the result."""


class Parameter(collections.namedtuple("Parameter", "name unit default min max min_open range kind group description")):
    """One entry of the parameter registry.

    ``name`` (the paper's symbol), ``unit`` (as the interface takes it; angles in
    ``deg``), ``default`` (the paper's baseline), ``min`` and ``max`` with ``min_open``
    (True when ``min`` itself is not allowed), ``range`` (the same as text, e.g.
    ``"(0, 1000]"``), ``kind`` (``"real"``, ``"angle"``, ``"integer"`` or ``"choice"``: one of
    the names ``range`` lists, given as a string), ``group`` and
    ``description``.
    """
    __slots__ = ()


def parameters():
    """The parameter registry: a dict from name to :class:`Parameter`, in ``kite params`` order.

    >>> p = kitepower.parameters()["V0"]
    >>> p.unit, p.default, p.range
    ('m/s', 6.0, '(0, 40]')
    """
    return {d["name"]: Parameter(**d) for d in _core.registry()}


def baseline():
    """The paper's baseline design (Table 2) as a dict of every parameter, interface units
    (angles in degrees), IAD from Eq. 14. ``simulate(baseline())`` is ``simulate()``."""
    return _core.baseline()


def metric_names():
    """The metrics a successful evaluation reports, in output order (docs/formats.md)."""
    return list(_core.metric_names())


methods = tuple(_core.method_names())
statuses = tuple(_core.status_names())


class SimulationResult:
    """The result of :func:`simulate`.

    Attributes
    ----------
    status : str
        ``converged`` or ``completed`` for a valid result; otherwise what went wrong
        (``not_converged``, ``no_oscillation``, ``kite_out_of_range``, ``arm_out_of_range``,
        ``unstable_orbit``, ``solver_failed``, ``alpha_out_of_range``, ``non_finite``). See :attr:`ok`.
    message : str
        What happened, for a person; empty when there is nothing to add.
    metrics : dict
        The metrics by name (docs/formats.md, "Metrics"): ``power_W``, ``cp``,
        ``period_s``, ... Counts (``cycles``, ``orbit_iterations``, ``rhs_evaluations``)
        are ints. A metric that was not computed is absent.
    parameters : dict
        Every parameter as evaluated, interface units (angles in degrees).
    method : str
        ``orbit``, ``converged`` or ``paper``.
    trace : dict of numpy.ndarray or None
        With ``trace=True`` and a valid result, the reported cycle(s) by column, one
        entry per integration step and event: ``t_s`` (s), ``theta_deg``, ``phi_deg``,
        ``alpha_deg``, ``alpha_eff_deg``, ``gamma_deg``, ``beta_deg`` (deg),
        ``omega_radps``, ``omegaG_radps``, ``omegaF_radps`` (rad/s), ``V2A_mps``,
        ``VK_mps``, ``VR_mps`` (m/s), ``Ft_N`` (N), ``CL``, ``CD`` (-), ``PK_W``,
        ``PLOAD_W`` (W), ``x_m``, ``z_m`` (m) and ``engaged`` (bool): the columns of
        ``kite simulate --trace``. None otherwise.
    seed : numpy.ndarray or None
        For ``orbit`` and ``converged`` with a valid result, the orbit's section state,
        period and return-map Jacobian (43 numbers): pass it as ``simulate(...,
        warm=result.seed)`` to start a neighbouring design from this orbit.
    seconds : float
        Wall time of the evaluation itself (the C++ call, without the Python layer).
    """

    __slots__ = ("status", "message", "metrics", "_params", "_dict", "method", "trace", "seed", "seconds")

    def __init__(self, status, message, metrics, params, method, trace, seed, seconds):
        self.status = status
        self.message = message
        self.metrics = metrics
        self._params = params
        self._dict = None
        self.method = method
        self.trace = trace
        self.seed = seed
        self.seconds = seconds

    @property
    def parameters(self):
        """Every parameter as evaluated, interface units (angles in degrees)."""
        if self._dict is None:
            self._dict = self._params.to_dict()
        return self._dict

    @property
    def ok(self):
        """True for a valid result (status ``converged`` or ``completed``)."""
        return self.status in ("converged", "completed")

    def to_dict(self):
        """The result as ``kite simulate`` writes it: ``{"parameters", "method", "status",
        "message"?, "metrics"}``."""
        d = {"parameters": dict(self.parameters), "method": self.method, "status": self.status}
        if self.message:
            d["message"] = self.message
        d["metrics"] = dict(self.metrics)
        return d

    def __repr__(self):
        m = self.metrics
        extra = "".join(f", {k} {m[k]:.6g}" for k in ("power_W", "cp") if k in m)
        msg = f": {self.message}" if self.message and not self.ok else ""
        return f"<kitepower.SimulationResult {self.status} (method {self.method}){extra}{msg}>"


def _is_path(x):
    return isinstance(x, (str, bytes, os.PathLike))


def _plain(x):
    """NumPy values and arrays as plain Python for json.dumps."""
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, (range, tuple)):
        return list(x)
    raise TypeError(f"{type(x).__name__} is not a JSON value")


def _study_args(study, what):
    if _is_path(study):
        return None, os.fsdecode(study)
    if isinstance(study, dict):
        try:
            return json.dumps(study, default=_plain), None
        except (TypeError, ValueError) as e:
            raise InputError(f"study: {e}") from None
    raise InputError(f"{what}: expected a study as a dict or the path of a study file, got {type(study).__name__}")


def simulate(params=None, method="orbit", trace=False, warm=None, **overrides):
    """Evaluate one design, as ``kite simulate`` does, and return a :class:`SimulationResult`.

    Parameters
    ----------
    params : dict, str or path-like, optional
        Parameters by name (``{"WLOAD": 100, "V0": 7}``) or the path of a parameter file;
        anything not given keeps its baseline value (Table 2). Units as ``kite params``
        lists them: angles in degrees.
    method : {"orbit", "converged", "paper"}
        ``orbit`` (default): the periodic orbit by Newton's method on the return map;
        ``converged``: march until successive cycles agree (the reference; slow);
        ``paper``: the paper's procedure (60 s of RK4 from rest).
    trace : bool
        Also return the time trace of the reported cycle(s) as NumPy arrays
        (:attr:`SimulationResult.trace`).
    warm : numpy.ndarray, optional
        The ``seed`` of an earlier result: ``orbit`` and ``converged`` start from that
        orbit instead of from rest (a neighbouring design converges in fewer steps; the
        answer agrees with a cold start to the orbit tolerance). ``paper`` ignores it.
    **overrides
        Parameters by name, applied after ``params``: ``simulate(V0=7, WLOAD=120)``.

    Returns
    -------
    SimulationResult
        ``.status``, ``.message``, ``.metrics``, ``.parameters``, ``.trace``, ``.seed``.
        A run that fails is a status on the result, not an exception.

    Raises
    ------
    InputError
        An unknown parameter or method name, or a value out of range, with the same
        message as the ``kite`` program's.

    The numbers are those of ``kite simulate`` for the same design, bit for bit. The
    GIL is released while the design is evaluated.

    Examples
    --------
    >>> r = kitepower.simulate(V0=7, WLOAD=120)
    >>> r.status, round(r.metrics["power_W"], 1)
    >>> r = kitepower.simulate("studies/paper/baseline.json", method="converged", trace=True)
    >>> r.trace["t_s"], r.trace["theta_deg"]
    """
    if params is None:
        values = {}
        file = None
    elif _is_path(params):
        values = {}
        file = os.fsdecode(params)
    elif isinstance(params, dict):
        values = dict(params)
        file = None
    else:
        raise InputError(f"params: expected a dict of parameters or the path of a parameter file, got "
                         f"{type(params).__name__}")
    if overrides:
        values.update(overrides)
    if not isinstance(method, str):
        raise InputError(f"method: expected one of {', '.join(methods)}, got {method!r}")
    return SimulationResult(*_core.simulate(file, values, "simulate", method, bool(trace), warm))


def sweep(study, threads=None, output=None, resume=False, progress=None):
    """Evaluate every point of a sweep study in parallel, as ``kite sweep`` does, and
    return its :class:`Grid`.

    Parameters
    ----------
    study : dict, str or path-like
        A sweep study (docs/formats.md, "Sweep studies") as a dict, or the path of a
        study file: ``{"name", "axes", "method"?, "base"?, "links"?, "warm_start"?}``.
        Axis values may be NumPy arrays.
    threads : int, optional
        Worker threads; None or 0 for one per core. The grid is the same on any number.
    output : str or path-like, optional
        Also write the grid (JSON, and the CSV beside it) to this file, as ``kite sweep
        --output`` does, with a checkpoint ``OUTPUT.checkpoint`` while it runs.
    resume : bool
        Continue an interrupted sweep from the checkpoint of ``output``.
    progress : callable, optional
        Called as ``progress(done, total)`` from the calling thread, at most every 50 ms
        while points finish.

    Returns
    -------
    Grid
        ``.points``, ``.to_records()``, ``.to_pandas()``, ``.metric(name)``.

    Raises
    ------
    InputError
        A malformed study, an unwritable output, a checkpoint without ``resume=True``.
    KeyboardInterrupt
        Ctrl-C stops the sweep within a second (the points running finish; the engine's
        threads stop between points). The points done are kept: in the checkpoint when
        ``output`` is given (call again with ``resume=True`` to finish), and in the
        exception's ``grid`` attribute (a partial :class:`Grid`).

    The engine runs on its own threads with the GIL released, so other Python threads
    go on while a sweep runs. A point that fails keeps its status and the sweep goes on.
    """
    text, path = _study_args(study, "sweep")
    out = os.fsdecode(output) if output is not None else None
    doc, indices, varying, total, interrupted, checkpoint = _core.sweep(text, path, threads, out, bool(resume),
                                                                        progress)
    grid = Grid(json.loads(doc), indices, varying, total, not interrupted)
    if interrupted:
        where = (f"; they are kept in {checkpoint}: call sweep(..., output={out!r}, resume=True) to finish"
                 if checkpoint else "")
        e = KeyboardInterrupt(f"sweep stopped: {len(indices)} of {total} points done{where}")
        e.grid = grid
        e.checkpoint = checkpoint or None
        raise e
    return grid


def sweep_grid(base=None, axes=None, method="orbit", threads=None, warm_start=True, links=None, name="sweep_grid",
               output=None, resume=False, progress=None):
    """Sweep the product of some axes around a base design: a study without a file.

    Parameters
    ----------
    base : dict, optional
        Parameters by name for every point (the rest keep their baseline values).
    axes : dict
        Parameter name -> values (a list or a NumPy array), combined as a product, the
        first axis outermost: ``{"WLOAD": np.linspace(20, 200, 37), "V0": [5, 6, 7]}``
        gives 111 points, V0 varying fastest.
    method : {"orbit", "converged", "paper"}
    threads, output, resume, progress
        As for :func:`sweep`.
    warm_start : bool
        Start each point from its neighbour's orbit along the last axis (the cost
        changes, not the answer).
    links : dict, optional
        Parameter -> (source parameter, factor): set the parameter to factor x the
        source's value at each point, e.g. ``{"WK": ("AK", 2.2)}``.
    name : str
        The study's name (in the grid).

    Returns
    -------
    Grid

    Equivalent to ``sweep({"name": name, "method": method, "base": base, "axes":
    [{"parameter": k, "values": v}, ...], "links": [...], "warm_start": warm_start})``.
    """
    if not axes:
        raise InputError("sweep_grid: axes: expected at least one axis, {NAME: values, ...}")
    if not isinstance(axes, dict):
        raise InputError(f"sweep_grid: axes: expected a dict {{NAME: values, ...}}, got {type(axes).__name__}")
    study = {"name": name, "method": method, "warm_start": bool(warm_start), "base": dict(base or {}),
             "axes": [{"parameter": k, "values": np.atleast_1d(np.asarray(v)).tolist()
                       if not isinstance(v, list) else v} for k, v in axes.items()]}
    if links:
        study["links"] = [{"parameter": k, "proportional_to": src, "factor": factor}
                          for k, (src, factor) in links.items()]
    return sweep(study, threads=threads, output=output, resume=resume, progress=progress)


def optimize(study, threads=None):
    """Run an optimisation study, as ``kite optimize`` does, and return an :class:`OptimizeResult`.

    Parameters
    ----------
    study : dict, str or path-like
        An optimisation study (docs/formats.md, "Optimisation studies") as a dict or the
        path of a study file: ``{"variables", "objective", "constraints"?, "global"?,
        "local"?, "starts"?, "seed"?, "base"?, "method"?, "continuation"?}``. A ``base``
        given as a file name is read relative to the study file (to the current
        directory for a dict).
    threads : int, optional
        Worker threads for the local starts; None or 0 for one per core. The outcome is
        the same on any number.

    Returns
    -------
    OptimizeResult
        ``.success``, ``.best`` (every parameter), ``.x`` (the variables), ``.objective``,
        ``.metrics``, ``.margins`` (constraint margins), ``.history`` (NumPy arrays),
        ``.steps`` (a continuation's outcomes).

    Raises
    ------
    InputError
        A malformed study, with the message of ``kite optimize``.

    The GIL is released while it runs. Finding no feasible design is ``success=False``,
    not an exception.
    """
    text, path = _study_args(study, "optimize")
    doc, variables, continuation = _core.optimize(text, path, os.getcwd(), threads)
    return OptimizeResult(json.loads(doc), variables, continuation)

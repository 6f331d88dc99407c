"""The robot health index (RHI): a fuzzy system RAEI, RTI -> RHI (paper 001 §3.3).

Two inference schemes, chosen in config:

- ``defuzzification: centroid`` (the paper's Mamdani system, ``conf/fuzzy/rhi_mamdani.yaml``):
  min AND, min implication, max aggregation, centroid of the aggregated set.
- ``defuzzification: weighted_average`` (the default, ``conf/fuzzy/rhi_monotone.yaml``): each
  rule's firing strength weighs the centroid of its output set. With ``conjunction: product``,
  input sets that form a partition (memberships summing to 1, only neighbours overlapping) and
  a rule table whose output never falls when an input rises, RHI interpolates the table
  between the set cores and never rises as RAEI or RTI falls.

Universes, sets and the rule base are data. `evaluate` is vectorised over points;
`reference_evaluate` computes the same system point by point with scikit-fuzzy (its
ControlSystemSimulation for the centroid scheme), for equivalence tests and the benchmark.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from robodiag.errors import ConfigError, DataError
from robodiag.registry import component
from robodiag_health.membership import MembershipFunction, parse_set, uncovered

WHERE = "fuzzy"
#: Points per block in `evaluate` (bounds memory to block x resolution floats).
BLOCK = 256
CONJUNCTIONS = ("min", "product")
DEFUZZIFICATIONS = ("centroid", "weighted_average")


def _universe(spec: Any, where: str) -> tuple[float, float]:
    ok = isinstance(spec, (list, tuple)) and len(spec) == 2
    if not ok or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in spec):
        raise ConfigError(f"{where}.universe: give [low, high] as two numbers, got {spec!r}")
    low, high = float(spec[0]), float(spec[1])
    if not (np.isfinite(low) and np.isfinite(high) and low < high):
        raise ConfigError(f"{where}.universe: need finite low < high, got {list(spec)}")
    return low, high


def _probe_grid(universe: tuple[float, float], sets: list, n: int) -> np.ndarray:
    """`n` even points over `universe` plus every set breakpoint inside it (sorted, unique)."""
    breakpoints = [p for mf in sets for p in mf.points if universe[0] <= p <= universe[1]]
    return np.union1d(np.linspace(*universe, n), breakpoints)


def _variable(spec: Any, where: str, grid_size: int) -> tuple[tuple[float, float], list]:
    """Universe and sets of one variable, checked for full coverage of the universe."""
    if not isinstance(spec, Mapping) or "universe" not in spec or "sets" not in spec:
        raise ConfigError(f"{where}: a variable needs 'universe' and 'sets', got {spec!r}")
    extra = set(spec) - {"universe", "sets", "name"}
    if extra:
        raise ConfigError(f"{where}: unknown key(s) {sorted(extra)}; allowed: universe, sets")
    universe = _universe(spec["universe"], where)
    sets_spec = spec["sets"]
    if not isinstance(sets_spec, Mapping) or not sets_spec:
        raise ConfigError(f"{where}.sets: give at least one named set, got {sets_spec!r}")
    sets = [parse_set(str(label), s, f"{where}.sets") for label, s in sets_spec.items()]
    hole = uncovered(sets, _probe_grid(universe, sets, grid_size))
    if hole is not None:
        raise ConfigError(
            f"{where}.sets: the membership functions leave [{hole[0]:.4g}, {hole[1]:.4g}] of the "
            f"universe {list(universe)} uncovered; widen or add a set so every value belongs to one"
        )
    return universe, sets


@component("fuzzy", "rhi_mamdani")
class RhiMamdani:
    """Fuzzy robot health index RHI(RAEI, RTI) (module docstring: the two schemes).

    Parameters:
        inputs: ``{raei: {universe: [0, 1], sets: {low: {shape, points}, ...}}, rti: {...}}``.
        output: ``{name: rhi, universe: [0, 1], sets: {good: {...}, ...}}``.
        rules: ``[{raei: high, rti: high, rhi: good}, ...]``; each names one set per input and
            the output set it implies.
        resolution: points of the discretised output universe (and of scikit-fuzzy's universes).
        conjunction: ``min`` (the paper's AND) or ``product``.
        defuzzification: ``centroid`` (min implication, max aggregation, centroid: the paper's)
            or ``weighted_average`` (firing strengths weigh the output sets' centroids).
    """

    input_names = ("raei", "rti")

    def __init__(self, inputs: dict, output: dict, rules: list, resolution: int = 1001,
                 conjunction: str = "min", defuzzification: str = "centroid") -> None:
        self.inputs = inputs
        self.output = output
        self.rules = rules
        self.resolution = resolution
        self.conjunction = conjunction
        self.defuzzification = defuzzification

    # ----------------------------------------------------------------- fit
    def fit(self, X: Any = None, y: Any = None) -> RhiMamdani:
        """Validate the rule base and precompute the output membership grids."""
        self._reference = None  # the scikit-fuzzy twin of the rule base is rebuilt on demand
        if not isinstance(self.resolution, int) or self.resolution < 11:
            raise ConfigError(f"{WHERE}.resolution must be an integer >= 11, got {self.resolution}")
        for key, allowed in (("conjunction", CONJUNCTIONS),
                             ("defuzzification", DEFUZZIFICATIONS)):
            if getattr(self, key) not in allowed:
                raise ConfigError(f"{WHERE}.{key} '{getattr(self, key)}' is unknown; choose "
                                  f"{' or '.join(allowed)}")
        if not isinstance(self.inputs, Mapping) or set(self.inputs) != set(self.input_names):
            got = sorted(self.inputs) if isinstance(self.inputs, Mapping) else self.inputs
            raise ConfigError(
                f"{WHERE}.inputs must define exactly {', '.join(self.input_names)}; got {got}"
            )
        self.input_universes_: dict[str, tuple[float, float]] = {}
        self.input_sets_: dict[str, list[MembershipFunction]] = {}
        for name in self.input_names:
            universe, sets = _variable(self.inputs[name], f"{WHERE}.inputs.{name}", self.resolution)
            self.input_universes_[name], self.input_sets_[name] = universe, sets
        if not isinstance(self.output, Mapping):
            raise ConfigError(f"{WHERE}.output: give name, universe and sets, got {self.output!r}")
        self.output_name_ = str(self.output.get("name", "rhi"))
        if self.output_name_ in self.input_names:
            raise ConfigError(f"{WHERE}.output.name '{self.output_name_}' clashes with an input")
        universe, out_sets = _variable(self.output, f"{WHERE}.output", self.resolution)
        self.output_universe_ = np.linspace(*universe, self.resolution)
        self.output_sets_ = out_sets
        self.output_grid_ = np.stack([mf(self.output_universe_) for mf in out_sets])
        self.centroid_weights_ = np.stack(centroid_weights(self.output_universe_), axis=1)
        support = [np.flatnonzero(g > 0) for g in self.output_grid_]
        self.output_support_ = np.array([[s[0], s[-1] + 1] for s in support], dtype=np.intp)
        area, moment = (self.output_grid_ @ self.centroid_weights_).T
        with np.errstate(divide="ignore", invalid="ignore"):
            self.output_centroids_ = moment / area  # each output set's centroid in the universe
        grids = zip(out_sets, self.output_grid_, strict=True)
        empty = [mf.label for mf, g in grids if g.max() <= 0]
        if empty:
            raise ConfigError(
                f"{WHERE}.output.sets: {', '.join(empty)} lie outside the universe {list(universe)}"
            )
        self.rule_table_ = self._parse_rules()
        self._check_every_point_fires()
        return self

    def _parse_rules(self) -> np.ndarray:
        """Rules as an int array (rules, inputs + 1): set index per input, then output set."""
        if not isinstance(self.rules, (list, tuple)) or not self.rules:
            raise ConfigError(f"{WHERE}.rules: give a non-empty list of rules, got {self.rules!r}")
        columns = (*self.input_names, self.output_name_)
        labels = {n: [mf.label for mf in self.input_sets_[n]] for n in self.input_names}
        labels[self.output_name_] = [mf.label for mf in self.output_sets_]
        table = []
        for k, rule in enumerate(self.rules):
            where = f"{WHERE}.rules[{k}]"
            if not isinstance(rule, Mapping) or set(rule) != set(columns):
                raise ConfigError(
                    f"{where}: a rule names one set for each of {', '.join(columns)}, got {rule!r}"
                )
            row = []
            for col in columns:
                if rule[col] not in labels[col]:
                    raise ConfigError(
                        f"{where}: unknown {col} set '{rule[col]}'; "
                        f"{col} has: {', '.join(labels[col])}"
                    )
                row.append(labels[col].index(rule[col]))
            table.append(row)
        return np.asarray(table, dtype=np.intp)

    def _check_every_point_fires(self) -> None:
        """ConfigError if some input combination fires no rule (its RHI would be undefined)."""
        axes = [
            _probe_grid(self.input_universes_[name], self.input_sets_[name], 201)
            for name in self.input_names
        ]
        mesh = np.meshgrid(*axes, indexing="ij")
        strength = self._rule_strengths([m.ravel() for m in mesh]).max(axis=1)
        dead = np.flatnonzero(strength <= 0.0)
        if dead.size:
            named = zip(self.input_names, mesh, strict=True)
            point = ", ".join(f"{n}={m.ravel()[dead[0]]:.4g}" for n, m in named)
            raise ConfigError(
                f"{WHERE}.rules: no rule fires at {point} ({dead.size} grid points); "
                "add rules so every combination of overlapping input sets has one"
            )

    def validate_config(self) -> None:
        """Raise ConfigError if the rule base is unusable (what `fit` checks), before a run."""
        self.fit()

    # ------------------------------------------------------------ evaluate
    def memberships(self, name: str, values: np.ndarray) -> np.ndarray:
        """Membership of `values` (n,) in each set of input `name`, shape (n, sets)."""
        return np.stack([mf(values) for mf in self.input_sets_[name]], axis=-1)

    def _rule_strengths(self, columns: list[np.ndarray]) -> np.ndarray:
        """Firing strength (min AND) of every rule at every point, shape (n, rules)."""
        first, *others = (self.memberships(name, columns[j])[:, self.rule_table_[:, j]]
                          for j, name in enumerate(self.input_names))
        strength: np.ndarray = first
        for mu in others:
            if self.conjunction == "product":
                strength = strength * mu
            else:
                strength = np.minimum(strength, mu)
        return strength

    def _checked_inputs(self, raei: Any, rti: Any) -> tuple[list[np.ndarray], tuple[int, ...]]:
        try:
            arrays = np.broadcast_arrays(np.asarray(raei, float), np.asarray(rti, float))
        except (TypeError, ValueError) as exc:
            raise DataError(
                f"{WHERE} rhi_mamdani: raei and rti must be numbers or broadcastable arrays ({exc})"
            ) from None
        columns = []
        for name, values in zip(self.input_names, arrays, strict=True):
            low, high = self.input_universes_[name]
            flat = values.ravel()
            bad = np.flatnonzero(~np.isfinite(flat) | (flat < low) | (flat > high))
            if bad.size:
                raise DataError(
                    f"{WHERE} rhi_mamdani: {name} = {float(flat[bad[0]]):g} (index {bad[0]}, "
                    f"{bad.size} value(s)) is outside its universe [{low:g}, {high:g}]; health "
                    "indices are overlap fractions in [0, 1], check how they were computed"
                )
            columns.append(flat)
        return columns, arrays[0].shape

    def evaluate(self, raei: Any, rti: Any) -> np.ndarray | float:
        """RHI for scalars or broadcastable arrays of RAEI and RTI (a float for scalars)."""
        if not hasattr(self, "rule_table_"):
            self.fit()
        columns, shape = self._checked_inputs(raei, rti)
        if self.defuzzification == "weighted_average":
            strength = self._rule_strengths(columns)
            centroids = self.output_centroids_[self.rule_table_[:, -1]]
            result = ((strength @ centroids) / strength.sum(axis=1)).reshape(shape)
            return float(result) if result.ndim == 0 else result
        n = columns[0].size
        out = np.empty(n)
        x = self.output_universe_
        consequent = self.rule_table_[:, -1]
        for start in range(0, n, BLOCK):  # blocks bound memory; each block is one array op
            block = [c[start : start + BLOCK] for c in columns]
            strength = self._rule_strengths(block)
            aggregated = np.zeros((strength.shape[0], x.size))
            for k, (lo, hi) in enumerate(self.output_support_):
                cut = strength[:, consequent == k]
                if cut.shape[1]:  # clip set k at its level, aggregate by max on its support
                    level = cut.max(axis=1, keepdims=True)
                    part = aggregated[:, lo:hi]
                    np.maximum(part, np.minimum(level, self.output_grid_[k, lo:hi]), out=part)
            area, moment = (aggregated @ self.centroid_weights_).T
            out[start : start + BLOCK] = moment / area
        result = out.reshape(shape)
        return float(result) if result.ndim == 0 else result

    # --------------------------------------------------------- reference
    def reference_system(self) -> Any:
        """The same rule base as a scikit-fuzzy ControlSystem (built once, lazily)."""
        if getattr(self, "_reference", None) is not None:
            return self._reference
        if not hasattr(self, "rule_table_"):
            self.fit()
        import skfuzzy as fuzz
        from skfuzzy import control as ctrl

        def variable(kind: Any, name: str, universe: tuple[float, float], sets: list) -> Any:
            grid = np.linspace(*universe, self.resolution)
            var = kind(grid, name)
            for mf in sets:
                var[mf.label] = fuzz.trapmf(grid, list(mf.corners))
            return var

        antecedents = [
            variable(ctrl.Antecedent, n, self.input_universes_[n], self.input_sets_[n])
            for n in self.input_names
        ]
        out_universe = (float(self.output_universe_[0]), float(self.output_universe_[-1]))
        consequent = variable(ctrl.Consequent, self.output_name_, out_universe, self.output_sets_)
        consequent.defuzzify_method = "centroid"
        rules = []
        for row in self.rule_table_:
            named = zip(antecedents, self.input_names, row[:-1], strict=True)
            terms = [var[self.input_sets_[n][i].label] for var, n, i in named]
            condition = terms[0]
            for term in terms[1:]:
                condition = condition & term
            rules.append(ctrl.Rule(condition, consequent[self.output_sets_[row[-1]].label]))
        self._reference = ctrl.ControlSystem(rules)
        return self._reference

    def reference_evaluate(self, raei: Any, rti: Any) -> np.ndarray | float:
        """RHI computed with scikit-fuzzy, one point at a time (slow): its
        ControlSystemSimulation for the centroid scheme, its membership functions and
        centroid for the weighted average."""
        if not hasattr(self, "rule_table_"):
            self.fit()
        if self.defuzzification == "weighted_average":
            return self._reference_weighted_average(raei, rti)
        from skfuzzy import control as ctrl

        from robodiag_health.skfuzzy_compat import quiet_skfuzzy

        system = self.reference_system()
        columns, shape = self._checked_inputs(raei, rti)
        simulation = ctrl.ControlSystemSimulation(system, cache=False)
        out = np.empty(columns[0].size)
        with quiet_skfuzzy():
            for k in range(out.size):
                for name, values in zip(self.input_names, columns, strict=True):
                    simulation.input[name] = float(values[k])
                simulation.compute()
                out[k] = simulation.output[self.output_name_]
        result = out.reshape(shape)
        return float(result) if result.ndim == 0 else result

    def _reference_weighted_average(self, raei: Any, rti: Any) -> np.ndarray | float:
        import skfuzzy as fuzz

        columns, shape = self._checked_inputs(raei, rti)
        grids = {n: np.linspace(*self.input_universes_[n], self.resolution)
                 for n in self.input_names}
        x = self.output_universe_
        centroids = [fuzz.defuzz(x, fuzz.trapmf(x, list(mf.corners)), "centroid")
                     for mf in self.output_sets_]
        out = np.empty(columns[0].size)
        for k in range(out.size):
            num = den = 0.0
            for row in self.rule_table_:
                grades = []
                for j, name in enumerate(self.input_names):
                    mf = self.input_sets_[name][row[j]]
                    grades.append(fuzz.interp_membership(
                        grids[name], fuzz.trapmf(grids[name], list(mf.corners)),
                        float(columns[j][k])))
                w = float(np.prod(grades)) if self.conjunction == "product" else min(grades)
                num, den = num + w * centroids[row[-1]], den + w
            out[k] = num / den
        result = out.reshape(shape)
        return float(result) if result.ndim == 0 else result


def centroid_weights(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weights (w_area, w_moment) so that ``mu @ w`` is the exact area and first moment of the
    piecewise-linear function with samples `mu` at the points `x`."""
    h = np.diff(x)
    w_area = np.zeros_like(x)
    w_area[:-1] += h / 2.0
    w_area[1:] += h / 2.0
    w_moment = np.zeros_like(x)
    w_moment[:-1] += x[:-1] * h / 2.0 + h**2 / 6.0  # as the left end of a segment
    w_moment[1:] += x[:-1] * h / 2.0 + h**2 / 3.0  # as the right end
    return w_area, w_moment

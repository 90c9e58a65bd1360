"""Static fault trees: basic events, AND, OR and k-of-n gates (thesis 6.2).

For independent basic events:

* minimal cut sets, built bottom-up (OR: union of the inputs' families,
  AND: their cross product, k-of-n: the union over k-subsets of the AND)
  and reduced to the minimal ones;
* the exact probability of any gate, by Shannon expansion of the union of
  its cut sets, P(F) = p P(F | x) + (1 - p) P(F | not x), memoized: exact
  also when an event feeds several gates (where the gate-by-gate product
  and sum formulas are wrong), unlike the rare-event sum of the cut sets;
* Birnbaum importance P(top | x) - P(top | not x) and Fussell-Vesely
  importance P(some cut set with x) / P(top), both exact.

A tree is read from TOML (see missions/wikilauncher-faults.toml); every
mistake is reported with the line it is on.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from itertools import combinations
import math
from pathlib import Path
from typing import Iterable, Mapping

from .printed import Check
from ..tomlsource import TomlInputError, Table, TomlDocument

CutSet = frozenset[str]
Family = frozenset[CutSet]

GATE_TYPES = ("and", "or", "kofn")


@dataclass(frozen=True)
class Event:
    name: str
    probability: float
    label: str = ""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.probability) and 0.0 <= self.probability <= 1.0):
            raise ValueError(f"event '{self.name}': probability must be in [0, 1], not {self.probability}")


@dataclass(frozen=True)
class Gate:
    name: str
    kind: str                   # and | or | kofn
    inputs: tuple[str, ...]
    k: int | None = None        # kofn only
    label: str = ""
    printed: str | None = None  # the document's figure for this gate

    def __post_init__(self) -> None:
        if self.kind not in GATE_TYPES:
            raise ValueError(f"gate '{self.name}': type must be one of {', '.join(GATE_TYPES)}, not '{self.kind}'")
        if not self.inputs:
            raise ValueError(f"gate '{self.name}' has no inputs")
        if self.kind == "kofn" and not (self.k is not None and 1 <= self.k <= len(self.inputs)):
            raise ValueError(f"gate '{self.name}': k must be between 1 and {len(self.inputs)}, not {self.k}")

    @property
    def needed(self) -> int:
        """How many inputs must fail for the gate to fail."""
        return {"and": len(self.inputs), "or": 1}.get(self.kind, self.k or 0)


def minimize(family: Iterable[CutSet]) -> Family:
    """Drop every cut set that contains another."""
    kept: list[CutSet] = []
    for cut in sorted(set(family), key=len):
        if not any(other <= cut for other in kept):
            kept.append(cut)
    return frozenset(kept)


def _and(families: Iterable[Family]) -> Family:
    result: Family = frozenset([frozenset()])
    for family in families:
        result = minimize(a | b for a in result for b in family)
    return result


def _or(families: Iterable[Family]) -> Family:
    return minimize(cut for family in families for cut in family)


def union_probability(family: Family, p: Mapping[str, float]) -> float:
    """Exact P(at least one cut set has all its events), independent events."""

    @lru_cache(maxsize=None)
    def prob(fam: Family) -> float:
        if not fam:
            return 0.0
        if frozenset() in fam:
            return 1.0
        counts: dict[str, int] = {}
        for cut in fam:
            for name in cut:
                counts[name] = counts.get(name, 0) + 1
        pivot = max(sorted(counts), key=counts.__getitem__)
        happened = minimize(cut - {pivot} for cut in fam)
        not_happened = frozenset(cut for cut in fam if pivot not in cut)
        return p[pivot] * prob(happened) + (1.0 - p[pivot]) * prob(not_happened)

    return prob(minimize(family))


def cut_set_probability(cut: CutSet, p: Mapping[str, float]) -> float:
    # in name order: a set's own order follows the hash seed, and a product
    # taken in another order may differ in its last bit
    return math.prod(p[name] for name in sorted(cut))


def ordered(family: Iterable[CutSet]) -> list[CutSet]:
    """Cut sets in a fixed order (size, then names), whatever the hash seed."""
    return sorted(family, key=lambda cut: (len(cut), sorted(cut)))


@dataclass(frozen=True)
class FaultTree:
    name: str
    top: str
    events: Mapping[str, Event]
    gates: Mapping[str, Gate]
    source: str = ""

    def __post_init__(self) -> None:
        for name in self.events:
            if name in self.gates:
                raise ValueError(f"'{name}' is both an event and a gate")
        if self.top not in self.gates and self.top not in self.events:
            raise ValueError(f"top event '{self.top}' is neither an event nor a gate")
        for gate in self.gates.values():
            for child in gate.inputs:
                if child not in self.gates and child not in self.events:
                    raise ValueError(f"gate '{gate.name}': input '{child}' is not defined")
        cycle = find_cycle(self.gates)
        if cycle:
            raise ValueError(f"the tree has a cycle: {' -> '.join(cycle)}")

    @property
    def probabilities(self) -> dict[str, float]:
        return {name: e.probability for name, e in self.events.items()}

    def cut_sets(self, node: str | None = None) -> Family:
        memo: dict[str, Family] = {}

        def of(name: str) -> Family:
            if name in memo:
                return memo[name]
            if name in self.events:
                result: Family = frozenset([frozenset([name])])
            else:
                gate = self.gates[name]
                inputs = [of(child) for child in gate.inputs]
                if gate.kind == "or":
                    result = _or(inputs)
                elif gate.kind == "and":
                    result = _and(inputs)
                else:
                    result = _or(_and(group) for group in combinations(inputs, gate.needed))
            memo[name] = result
            return result

        return of(self.top if node is None else node)

    def probability(self, node: str | None = None, fixed: Mapping[str, float] | None = None) -> float:
        """Exact probability of a gate (default: the top), some events'
        probabilities optionally fixed (0 or 1 for conditioning)."""
        p = self.probabilities
        p.update(fixed or {})
        return union_probability(self.cut_sets(node), p)

    def rare_event_sum(self, node: str | None = None) -> float:
        p = self.probabilities
        return sum(cut_set_probability(cut, p) for cut in ordered(self.cut_sets(node)))

    def min_cut_upper_bound(self, node: str | None = None) -> float:
        p = self.probabilities
        return 1.0 - math.prod(1.0 - cut_set_probability(cut, p)
                               for cut in ordered(self.cut_sets(node)))

    def birnbaum(self, event: str) -> float:
        return self.probability(fixed={event: 1.0}) - self.probability(fixed={event: 0.0})

    def fussell_vesely(self, event: str) -> float:
        top = self.probability()
        if top == 0.0:
            return math.nan
        with_event = frozenset(cut for cut in self.cut_sets() if event in cut)
        return union_probability(with_event, self.probabilities) / top

    def reachable_events(self) -> list[str]:
        return sorted({name for cut in self.cut_sets() for name in cut}
                      | ({self.top} if self.top in self.events else set()))


def find_cycle(gates: Mapping[str, Gate]) -> list[str] | None:
    """A list of gate names that closes on itself, or None."""
    state: dict[str, int] = {}          # 1 on the path, 2 done
    path: list[str] = []

    def visit(name: str) -> list[str] | None:
        state[name] = 1
        path.append(name)
        for child in gates[name].inputs:
            if child not in gates:
                continue
            if state.get(child) == 1:
                return path[path.index(child):] + [child]
            if child not in state:
                found = visit(child)
                if found:
                    return found
        path.pop()
        state[name] = 2
        return None

    for name in gates:
        if name not in state:
            found = visit(name)
            if found:
                return found
    return None


@dataclass(frozen=True)
class Risk:
    """Chance that one fragment landing anywhere in an area covers a given
    spot: fragment area over exposed area (thesis 6.2.1)."""
    fragment_area: float        # m^2
    exposed_area: float         # m^2
    printed: str | None = None

    def __post_init__(self) -> None:
        if not (self.fragment_area > 0 and self.exposed_area > 0):
            raise ValueError("fragment and exposed areas must be positive")
        if self.fragment_area > self.exposed_area:
            raise ValueError("the fragment area cannot exceed the exposed area")

    @property
    def probability(self) -> float:
        return self.fragment_area / self.exposed_area


@dataclass(frozen=True)
class FaultTreeReport:
    tree: FaultTree
    risk: Risk | None = None
    reference_source: str = ""

    def to_dict(self) -> dict:
        tree = self.tree
        p = tree.probabilities
        top = tree.probability()
        gates = []
        checks = []
        notes = []
        for gate in tree.gates.values():
            exact = tree.probability(gate.name)
            gates.append({"name": gate.name, "label": gate.label, "type": gate.kind,
                          "k": gate.needed, "inputs": list(gate.inputs),
                          "probability": exact, "rare_event_sum": tree.rare_event_sum(gate.name),
                          "printed": gate.printed})
            if gate.printed is not None:
                check = Check(f"P({gate.name})", "", exact, gate.printed, self.reference_source)
                checks.append(check)
                if not check.agrees:
                    notes.append(self._disagreement(gate, exact))
        cut_sets = sorted(tree.cut_sets(), key=lambda c: (-cut_set_probability(c, p), sorted(c)))
        events = []
        for name in tree.reachable_events():
            events.append({"name": name, "label": tree.events[name].label,
                           "probability": p[name],
                           "birnbaum": tree.birnbaum(name),
                           "fussell_vesely": _finite_or_none(tree.fussell_vesely(name))})
        unused = sorted(set(tree.events) - set(tree.reachable_events()))
        if unused:
            notes.append(f"events that do not reach the top: {', '.join(unused)}")
        out = {
            "name": tree.name,
            "top": tree.top,
            "top_probability": top,
            "rare_event_sum": tree.rare_event_sum(),
            "min_cut_upper_bound": tree.min_cut_upper_bound(),
            "gates": gates,
            "minimal_cut_sets": [{"events": sorted(cut), "probability": cut_set_probability(cut, p)}
                                 for cut in cut_sets],
            "events": events,
            "risk": None,
            "checks": [],
            "notes": notes,
        }
        if self.risk is not None:
            out["risk"] = {"fragment_area_m2": self.risk.fragment_area,
                           "exposed_area_m2": self.risk.exposed_area,
                           "probability": self.risk.probability,
                           "printed": self.risk.printed}
            if self.risk.printed is not None:
                checks.append(Check("fragment area / exposed area", "", self.risk.probability,
                                    self.risk.printed, self.reference_source))
            notes.append("the fragment risk is the chance that one fragment, landing anywhere in the "
                         "exposed area, covers one given spot; the chance of hitting someone also "
                         "scales with how many people there are and their own area, which it leaves out")
        out["checks"] = [c.to_dict() for c in checks]
        return out

    def _disagreement(self, gate: Gate, exact: float) -> str:
        tree = self.tree
        inputs = ", ".join(f"{child} {tree.probability(child):.3g}" for child in gate.inputs)
        words = {"and": "the product of", "or": "at most the sum of", "kofn": "set by"}[gate.kind]
        said = (f"{gate.name}: the printed {gate.printed} does not follow from its own {gate.kind.upper()} "
                f"gate, which makes it {words} its inputs ({inputs}): {exact:.3g}")
        same = [child for child in gate.inputs
                if Check("", "", tree.probability(child), gate.printed).agrees]
        if same:
            said += (f"; the printed figure is that of its input {same[0]} alone, "
                     "as if the other inputs were certain")
        return said


def _finite_or_none(value: float) -> float | None:
    return value if math.isfinite(value) else None


GATE_KEYS = {"type", "inputs", "k", "label", "printed", "note"}
EVENT_KEYS = {"probability", "label", "note"}


def tree_from_document(doc: TomlDocument) -> FaultTreeReport:
    root = Table.root(doc)
    root.reject_unknown({"name", "note", "top", "source", "events", "gates", "risk"})
    top = root.string("top", required=True)
    events_table = root.sub("events", required=True)
    gates_table = root.sub("gates", required=True)
    events: dict[str, Event] = {}
    for table in events_table.tables_in():
        name = table.path[-1]
        table.reject_unknown(EVENT_KEYS)
        probability = table.number("probability", required=True)
        if not 0.0 <= probability <= 1.0:
            raise table.error(f"event '{name}': probability must be between 0 and 1, not {probability:g}",
                              "probability")
        events[name] = Event(name, probability, table.string("label", default=""))
    gates: dict[str, Gate] = {}
    for table in gates_table.tables_in():
        name = table.path[-1]
        if name in events:
            raise table.error(f"'{name}' is both an event and a gate")
        table.reject_unknown(GATE_KEYS)
        kind = table.string("type", required=True).lower().replace("-", "").replace("_", "")
        if kind not in GATE_TYPES:
            raise table.error(f"gate '{name}': type must be and, or or kofn, not '{table.get('type')}'", "type")
        inputs = table.get("inputs")
        if inputs is None or inputs == []:
            raise table.error(f"gate '{name}' has no inputs", "inputs" if inputs is not None else None)
        if not isinstance(inputs, list) or not all(isinstance(i, str) for i in inputs):
            raise table.error(f"gate '{name}': inputs must be a list of event or gate names", "inputs")
        if len(set(inputs)) != len(inputs):
            raise table.error(f"gate '{name}' lists an input twice", "inputs")
        k = table.integer("k")
        if kind == "kofn":
            if k is None:
                raise table.error(f"k-of-n gate '{name}' needs k")
            if not 1 <= k <= len(inputs):
                raise table.error(f"gate '{name}': k must be between 1 and {len(inputs)}, not {k}", "k")
        elif k is not None:
            raise table.error(f"gate '{name}': k is only for kofn gates", "k")
        gates[name] = Gate(name, kind, tuple(inputs), k, table.string("label", default=""),
                           table.printed("printed"))
    for gate_name, gate in gates.items():
        for child in gate.inputs:
            if child not in events and child not in gates:
                raise doc.error(f"gate '{gate_name}': input '{child}' is neither an event nor a gate",
                                ("gates", gate_name), "inputs")
    cycle = find_cycle(gates)
    if cycle:
        raise doc.error(f"the tree has a cycle: {' -> '.join(cycle)}", ("gates", cycle[-2]), "inputs")
    if top not in gates and top not in events:
        raise root.error(f"top event '{top}' is neither an event nor a gate", "top")
    risk = None
    risk_table = root.sub("risk")
    if risk_table is not None:
        risk_table.reject_unknown({"fragment_area", "exposed_area", "printed", "note"})
        fragment = risk_table.number("fragment_area", required=True, positive=True)
        exposed = risk_table.number("exposed_area", required=True, positive=True)
        if fragment > exposed:
            raise risk_table.error("the fragment area cannot exceed the exposed area", "fragment_area")
        risk = Risk(fragment, exposed, risk_table.printed("printed"))
    tree = FaultTree(root.string("name", default=Path(doc.source).stem), top, events, gates, doc.source)
    return FaultTreeReport(tree, risk, root.string("source", default=""))


def with_leaf(report: FaultTreeReport, node: str, probability: float, label: str) -> FaultTreeReport:
    """The tree with `node` (an event or a gate) replaced by a basic event of
    the given probability: a figure measured elsewhere (a campaign's
    P(leaving the safe area)) in place of the one the tree assumed. Events
    that fed only the replaced gate no longer reach the top (the report
    says so)."""
    tree = report.tree
    if node not in tree.events and node not in tree.gates:
        known = ", ".join(sorted([*tree.events, *tree.gates]))
        raise ValueError(f"the tree has no event or gate '{node}' (it has: {known})")
    gates = {k: v for k, v in tree.gates.items() if k != node}
    events = dict(tree.events)
    events[node] = Event(node, probability, label)
    new = FaultTree(tree.name, tree.top, events, gates, tree.source)
    return FaultTreeReport(new, report.risk, report.reference_source)

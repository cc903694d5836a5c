"""Evaluate grounded programs on a state: policies, options, action restrictions and effects, with traces."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from lark import Tree

from piprl.programs.builtins import BUILTINS, MAX_RANGE
from piprl.programs.errors import ProgramError
from piprl.programs.program import Declaration, Program

OutcomeKind = Literal["action", "option", "external"]
MAX_VECTOR = MAX_RANGE  # elements of any vector a program builds or reads from the state
MAX_ACTIONS = 1_000  # size of the action set Pi


def state_value(name: str, value: Any) -> bool | float | np.ndarray:
    """A state value as programs see it: a truth value, a finite number, or a vector of finite numbers.

    Raises:
        ValueError: anything else (text, mappings, complex numbers, NaN or infinity, vectors of more than
            ``MAX_VECTOR`` elements or more than two dimensions), naming the key.
    """
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | float | np.integer | np.floating):
        try:
            number = float(value)
        except OverflowError:
            number = float("inf")
        if not np.isfinite(number):
            raise ValueError(f"state value {name!r} is {value}, not a finite number")
        return number
    if isinstance(value, list | tuple | np.ndarray):
        if np.size(value) > MAX_VECTOR:
            raise ValueError(f"state value {name!r} has more than {MAX_VECTOR} elements")
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"state value {name!r} is not a vector of numbers") from None
        if arr.ndim > 2 or not np.isfinite(arr).all():
            raise ValueError(f"state value {name!r} must be a vector (or matrix) of finite numbers")
        return arr
    raise ValueError(f"state value {name!r} is a {type(value).__name__}; programs read numbers, truth values "
                     "and vectors of numbers")


@dataclass(frozen=True)
class TraceEntry:
    """One step of an evaluation: where, what was decided, and the state values it read."""

    declaration: str
    line: int | None
    text: str
    values: dict[str, Any] = field(default_factory=dict)

    def render(self) -> str:
        used = ", ".join(f"{k} = {_show(v)}" for k, v in self.values.items())
        return f"{self.declaration}:{self.line or '-'}  {self.text}" + (f"    [{used}]" if used else "")


@dataclass(frozen=True)
class Outcome:
    """What a policy decides, with probability ``probability``.

    ``kind`` is ``"action"`` (a declared Action with its ``value``), ``"option"`` (an Option to run, with
    the policy's local ``bindings`` such as ``waypoint``) or ``"external"`` (a framework policy such as the
    neural policy, with the ActionRestriction and Effects that guide it).
    """

    probability: float
    kind: OutcomeKind
    name: str
    value: Any = None
    bindings: dict[str, Any] = field(default_factory=dict)
    restriction: str | None = None
    effects: tuple[str, ...] = ()


@dataclass(frozen=True)
class PolicyResult:
    """A normalised distribution over outcomes; empty means *no action*: no statement fired."""

    outcomes: tuple[Outcome, ...]
    trace: tuple[TraceEntry, ...]

    @property
    def no_action(self) -> bool:
        return not self.outcomes

    def sample(self, rng: np.random.Generator) -> Outcome:
        if self.no_action:
            raise ProgramError("the policy chose no action in this state")
        p = np.array([o.probability for o in self.outcomes])
        return self.outcomes[int(rng.choice(len(p), p=p / p.sum()))]


@dataclass(frozen=True)
class RestrictionResult:
    """The allowed subset of the action set, in the action set's order."""

    allowed: np.ndarray
    trace: tuple[TraceEntry, ...]


@dataclass(frozen=True)
class EffectResult:
    """What effects say about the last decision.

    Attributes:
        cost: the cost after every ``Cost`` statement (unchanged if none fired).
        reward: the sum of ``Reward`` statements.
        predictions: ``name -> value`` of predictions (``S`` for ``S' -> …``).
        terminate: policies whose episode must end; ``reset`` whether to start a new one.
    """

    cost: float | None
    reward: float
    predictions: dict[str, Any]
    terminate: tuple[str, ...]
    reset: bool
    trace: tuple[TraceEntry, ...]


def _show(v: Any) -> str:
    if isinstance(v, np.ndarray):
        return "[" + ", ".join(_show(x) for x in v.ravel()[:12]) + (", …" if v.size > 12 else "") + "]"
    if isinstance(v, float | np.floating):
        return f"{float(v):.4g}"
    return str(v)


def _source(decl: Declaration, node) -> str:
    meta = getattr(node, "meta", None)
    line = getattr(meta, "line", None)
    return decl.lines[line - 1].strip() if line and 0 < line <= len(decl.lines) else decl.name


class _Evaluation:
    """One evaluation of a program against one state; memoises named values, records the trace."""

    def __init__(self, program: Program, state: Mapping[str, Any]):
        if not isinstance(state, Mapping):
            raise ProgramError(f"the state must map names to values, got a {type(state).__name__}",
                               program.files[0] if program.files else "<string>")
        self.p, self.state = program, state
        self.trace: list[TraceEntry] = []
        self.memo: dict[str, Any] = {}
        self.reads: dict[str, Any] | None = None
        self.stack: list[Declaration] = []
        # errors outside any declaration (reading the state for the program as a whole) name the program's file
        self.root = Declaration("program", "<program>", Tree("program", []),
                                program.files[0] if program.files else "<string>", ())

    # -------------------------------------------------------------------------- plumbing
    @property
    def decl(self) -> Declaration:
        return self.stack[-1] if self.stack else self.root

    def error(self, message: str, node) -> ProgramError:
        return self.decl.error(message, node)

    def note(self, node, text: str, values: dict | None = None) -> None:
        line = getattr(getattr(node, "meta", None), "line", None)
        self.trace.append(TraceEntry(self.decl.name, line, text, dict(values or {})))

    def judged(self, node, env) -> tuple[Any, dict]:
        """Evaluate a condition and collect the state values it read."""
        outer, self.reads = self.reads, {}
        try:
            value = self.expr(node, env)
        finally:
            reads, self.reads = self.reads, outer
            if outer is not None:
                outer.update(reads)
        return value, reads

    def enter(self, decl: Declaration):
        if len(self.stack) > 50:
            raise self.error("declarations nest more than 50 deep", decl.node)
        self.stack.append(decl)

    def leave(self) -> None:
        self.stack.pop()

    def run(self, fn, decl: Declaration, *args):
        """Run ``fn(decl, *args)`` turning arithmetic and indexing failures into ProgramErrors located at
        ``decl`` (the stack has unwound by the time they arrive here)."""
        try:
            with np.errstate(all="ignore"):
                return fn(decl, *args)
        except ProgramError:
            raise
        except RecursionError:
            raise decl.error("the program is nested too deeply to evaluate", decl.node) from None
        except (ValueError, TypeError, IndexError, ZeroDivisionError, OverflowError, KeyError) as e:
            raise decl.error(f"cannot evaluate: {e}", decl.node) from None

    def guard(self, fn, *args):
        """``fn(*args)``, its arithmetic and indexing failures located at the declaration being evaluated."""
        try:
            return fn(*args)
        except (ValueError, TypeError, IndexError, ZeroDivisionError, OverflowError, KeyError) as e:
            raise self.error(f"cannot evaluate: {e}", self.decl.node) from None

    # ------------------------------------------------------------------------ expressions
    def lookup(self, name: str, node, env: dict) -> Any:
        if name in env:
            return env[name]
        d = self.p.declarations.get(name)
        if d is not None:
            if name not in self.memo:
                self.enter(d)
                outer, self.reads = self.reads, None  # a trace names the feature, not what it reads
                try:
                    self.memo[name] = self.expr(d.node.children[1], {})
                finally:
                    self.reads = outer
                    self.leave()
            value = self.memo[name]
        else:
            if self.state.get(name) is None:
                term = self.p.vocabulary.get(name)
                raise self.error(f"the state has no value for {name!r}" + (f" ({term.description})" if term else ""),
                                 node)
            try:
                value = state_value(name, self.state[name])
            except ValueError as e:
                raise self.error(str(e), node) from None
        if self.reads is not None:
            self.reads[name] = value
        return value

    def truth(self, value: Any, node) -> bool:
        return truth(value, node, self.decl)

    def number(self, value: Any, node) -> float:
        return number(value, node, self.decl)

    def expr(self, node, env: dict) -> Any:
        what = node.data
        ch = node.children
        if what == "number":
            return float(ch[0])
        if what == "true":
            return True
        if what == "false":
            return False
        if what == "name":
            return self.lookup(str(ch[0]), node, env)
        if what == "state":
            return self.lookup("S", node, env)
        if what == "paren":
            return self.expr(ch[0], env)
        if what == "neg":
            return -self.arith(self.expr(ch[0], env), node)
        if what == "vector":
            items = [self.expr(c, env) for c in ch]
            if sum(np.size(i) for i in items) > MAX_VECTOR:
                raise self.error(f"a vector of more than {MAX_VECTOR} elements", node)
            return self.guard(lambda: np.array([np.asarray(i, dtype=float) for i in items], dtype=float))
        if what in ("sum", "product"):
            acc = self.arith(self.expr(ch[0], env), ch[0])
            for op, rhs in zip(ch[1::2], ch[2::2], strict=True):
                right = self.arith(self.expr(rhs, env), rhs)
                if str(op) in ("/", "%") and np.any(np.asarray(right, dtype=float) == 0):
                    raise self.error("division by zero", rhs)
                acc = self.finite(self.guard(_ARITH[str(op)], acc, right), node)
            return acc
        if what == "comparison":
            values = [self.expr(c, env) for c in ch[0::2]]
            return all(self.compare(str(op), a, b, node)
                       for op, a, b in zip(ch[1::2], values[:-1], values[1:], strict=True))
        if what == "and_expr":
            return all(self.truth(self.expr(c, env), c) for c in ch)
        if what == "or_expr":
            return any(self.truth(self.expr(c, env), c) for c in ch)
        if what == "not_":
            return not self.truth(self.expr(ch[0], env), ch[0])
        if what == "index":
            v, i = self.expr(ch[0], env), self.number(self.expr(ch[1], env), ch[1])
            return self.guard(lambda: np.asarray(v, dtype=float)[_as_index(i)])
        if what == "slice":
            v = self.expr(ch[0], env)
            bounds = {c.data: _as_index(self.number(self.expr(c.children[0], env), c)) for c in ch[1:]}
            return self.guard(lambda: np.asarray(v, dtype=float)[bounds.get("lower"):bounds.get("upper")])
        if what == "call":
            args = [self.expr(c, env) for c in ch[1:]]
            return self.finite(self.guard(lambda: BUILTINS[str(ch[0])](*args)), node)
        if what == "size":
            outer, self.reads = self.reads, None
            try:
                size = float(len(self.restriction(self.p.declarations[str(ch[1])])))
            finally:
                self.reads = outer
            if self.reads is not None:
                self.reads[f"#{ch[1]!s}"] = size
            return size
        if what == "policy_prob":
            return self.policy_probability(str(ch[0]), self.expr(ch[1], env), node)
        raise self.error(f"cannot evaluate {what}", node)  # pragma: no cover - the grammar has no other nodes

    def finite(self, v: Any, node) -> Any:
        return finite(v, node, self.decl)

    def arith(self, v: Any, node) -> Any:
        return arith(v, node, self.decl)

    def compare(self, op: str, a: Any, b: Any, node) -> bool:
        return compare(op, a, b, node, self.decl)

    def policy_probability(self, name: str, angle: Any, node) -> float:
        probs = np.asarray(self.lookup(name, node, {}), dtype=float)
        actions = np.asarray(self.lookup("Pi", node, {}), dtype=float)
        hit = np.flatnonzero(np.isclose(actions, self.number(angle, node)))
        if probs.shape != actions.shape or hit.size == 0:
            raise self.error(f"P({name})({_show(angle)}): the angle is not in Pi, or {name}'s probabilities "
                             "do not match Pi", node)
        return float(probs[hit[0]])

    # ------------------------------------------------------------------------- policies
    def policy(self, decl: Declaration, env: dict) -> list[Outcome]:
        self.enter(decl)
        try:
            body = decl.node.children[2] if decl.kind == "option" else decl.node.children[1]
            return self.policy_block(body, dict(env)) or []
        finally:
            self.leave()

    def policy_block(self, block: Tree, env: dict) -> list[Outcome] | None:
        for st in block.children:
            out = self.policy_statement(st, env)
            if out is not None:
                return out
        return None

    def branch(self, st: Tree, env: dict):
        """The block an if/elif/else statement picks (or None), noting each condition in the trace."""
        clauses = [(st.children[0], st.children[1])] + [
            (c.children[0], c.children[1]) if c.data == "elif_clause" else (None, c.children[0])
            for c in st.children[2:]]
        for cond, block in clauses:
            if cond is None:
                self.note(st, "else")
                return block
            value, reads = self.judged(cond, env)
            ok = self.truth(value, cond)
            self.note(cond, f"if {_source(self.decl, cond).split(':')[0].removeprefix('if ').removeprefix('elif ')}"
                      f" → {ok}", reads)
            if ok:
                return block
        return None

    def policy_statement(self, st: Tree, env: dict) -> list[Outcome] | None:
        if st.data == "assign":
            env[str(st.children[0])] = value = self.expr(st.children[1], env)
            self.note(st, f"{st.children[0]!s} := {_show(value)}")
            return None
        if st.data == "if_stmt":
            block = self.branch(st, env)
            return None if block is None else self.policy_block(block, env)
        if st.data == "execute":
            return self.execute(st, env)
        if st.data == "choice":
            return self.choice(st, env)
        raise self.error(f"unexpected {st.data} in a policy", st)  # pragma: no cover - grounding refuses it

    def choice(self, st: Tree, env: dict) -> list[Outcome]:
        weighted: list[tuple[float, list[Outcome]]] = []
        for alt in st.children:
            prob_node = alt.children[1] if alt.data == "inline_alternative" else alt.children[0]
            p = self.number(self.expr(prob_node.children[-1], env), prob_node)
            if not 0 < p <= 1:
                raise self.error(f"a probability must lie in (0, 1], got {p:g}", prob_node)
            sub = (self.policy_statement(alt.children[0], dict(env)) if alt.data == "inline_alternative"
                   else self.policy_block(alt.children[1], dict(env)))
            if not sub:
                raise self.error("this alternative chooses no action", alt)
            weighted.append((p, sub))
        total = sum(p for p, _ in weighted)
        self.note(st, f"probabilistic choice of {len(weighted)} alternatives (P sums to {total:.4g}, normalised)")
        return [Outcome(o.probability * p / total, o.kind, o.name, o.value, o.bindings, o.restriction, o.effects)
                for p, sub in weighted for o in sub]

    def execute(self, st: Tree, env: dict) -> list[Outcome] | None:
        name = str(st.children[0])
        d = self.p.declarations.get(name)
        if d is None:  # a framework policy
            restriction = next((str(c.children[0]) for c in st.children[1:] if c.data == "restricted"), None)
            effects = next((tuple(map(str, c.children)) for c in st.children[1:] if c.data == "affected"), ())
            self.note(st, f"Execute {name}" + (f" restricted by {restriction}" if restriction else "")
                      + (f" affected by {', '.join(effects)}" if effects else ""))
            return [Outcome(1.0, "external", name, None, dict(env), restriction, effects)]
        if d.kind == "action":
            value = self.lookup(name, st, {})
            self.note(st, f"Execute {name} (= {_show(value)})")
            return [Outcome(1.0, "action", name, value, dict(env))]
        if d.kind == "option":
            if not self.option_condition(d, "init", env):
                self.note(st, f"Option {name} cannot initiate here")
                return None
            self.note(st, f"Execute Option {name}" + (f" with {', '.join(f'{k} = {_show(v)}' for k, v in env.items())}"
                                                       if env else ""))
            return [Outcome(1.0, "option", name, None, dict(env))]
        self.note(st, f"Execute Policy {name}")
        return self.policy(d, env) or None

    def option_condition(self, decl: Declaration, which: str, env: dict) -> bool:
        node = decl.node.children[1] if which == "init" else decl.node.children[3]
        self.enter(decl)
        try:
            value, reads = self.judged(node, dict(env))
            ok = self.truth(value, node)
            self.note(node, f"{which} {_source(decl, node).removeprefix(which).strip()} → {ok}", reads)
            return ok
        finally:
            self.leave()

    # ---------------------------------------------------------------------- restrictions
    def restriction(self, decl: Declaration) -> np.ndarray:
        key = f"#{decl.name}"
        if key in self.memo:
            return self.memo[key]
        self.enter(decl)  # before reading Pi, so a bad Pi is reported in the restriction's own file
        try:
            actions = np.asarray(self.lookup("Pi", decl.node, {}), dtype=float)
            if actions.ndim != 1 or actions.size > MAX_ACTIONS:
                raise self.error(f"the action set Pi must be a vector of at most {MAX_ACTIONS} actions, "
                                 f"got shape {actions.shape}", decl.node)
            removed: list[float] = []
            result = self.restriction_block(decl.node.children[1], {}, actions, removed)
            if result is None:
                result = actions[~np.isin(actions, removed)]
            self.note(decl.node, f"allowed {_show(result)} ({len(result)} of {len(actions)})")
        finally:
            self.leave()
        self.memo[key] = result
        return result

    def restriction_block(self, block: Tree, env: dict, actions: np.ndarray, removed: list) -> np.ndarray | None:
        for st in block.children:
            if st.data == "assign":
                env[str(st.children[0])] = self.expr(st.children[1], env)
            elif st.data == "if_stmt":
                chosen = self.branch(st, env)
                if chosen is not None:
                    out = self.restriction_block(chosen, env, actions, removed)
                    if out is not None:
                        return out
            elif st.data == "restrict":
                removed.extend(np.ravel(np.asarray(self.expr(st.children[0], env), dtype=float)).tolist())
                self.note(st, f"Restrict {_show(np.asarray(removed))}")
            elif st.data == "ret":
                expr = st.children[0]
                mask = [self.truth(self.expr(expr, {**env, "angle": a}), expr) for a in actions]
                keep = actions[np.asarray(mask, dtype=bool)]
                return keep[~np.isin(keep, removed)]
        return None

    # --------------------------------------------------------------------------- effects
    def effect(self, decl: Declaration, acc: dict) -> None:
        self.enter(decl)
        try:
            self.effect_block(decl.node.children[1], {}, acc)
        finally:
            self.leave()

    def effect_block(self, block: Tree, env: dict, acc: dict) -> None:
        for st in block.children:
            if st.data == "assign":
                env[str(st.children[0])] = self.expr(st.children[1], env)
            elif st.data == "if_stmt":
                chosen = self.branch(st, env)
                if chosen is not None:
                    self.effect_block(chosen, env, acc)
            elif st.data == "reward":
                acc["reward"] += self.number(self.expr(st.children[0], env), st)
                self.note(st, f"Reward → total {_show(acc['reward'])}")
            elif st.data == "cost":
                before = acc["cost"]
                value, reads = self.judged(st.children[0], {**env, "cost": before})
                acc["cost"] = self.number(value, st)
                self.note(st, f"Cost {_show(before)} → {_show(acc['cost'])}", reads)
            elif st.data == "prediction":
                target = "S" if len(st.children) == 1 else str(st.children[0])
                acc["predictions"][target] = self.expr(st.children[-1], env)
                self.note(st, f"{target}' -> {_show(acc['predictions'][target])}")
            elif st.data == "terminate":
                acc["terminate"].append(str(st.children[0]))
                acc["reset"] = acc["reset"] or len(st.children) > 1
                self.note(st, f"Terminate {st.children[0]!s}" + (" and reset" if len(st.children) > 1 else ""))


# ------------------------------------------------------------ value semantics (shared with compiled programs)
def arith(v: Any, node, decl: Declaration) -> Any:
    """``v`` if it may take part in arithmetic (truth values may not)."""
    if isinstance(v, bool | np.bool_):
        raise decl.error("arithmetic on a truth value", node)
    return v


def finite(v: Any, node, decl: Declaration) -> Any:
    """``v`` if every number in it is finite (NaN and infinity never enter a decision silently)."""
    if type(v) is float or type(v) is np.float64:  # the common case, without building an array
        if math.isfinite(v):
            return v
        raise decl.error(f"the result is not a finite number ({_show(v)})", node)
    if isinstance(v, bool | np.bool_):
        return v
    arr = np.asarray(v)
    if arr.dtype.kind in "fc" and not np.isfinite(arr).all():
        raise decl.error(f"the result is not a finite number ({_show(v)})", node)
    return v


def truth(value: Any, node, decl: Declaration) -> bool:
    """A truth value (a one-element vector counts as its element)."""
    if isinstance(value, np.ndarray):
        if value.size != 1:
            raise decl.error("a vector is not a truth value; compare its elements instead", node)
        value = value.item()
    return bool(value)


def number(value: Any, node, decl: Declaration) -> float:
    """A number (a one-element vector counts as its element; truth values are not numbers)."""
    if isinstance(value, np.ndarray) and value.size == 1:
        value = value.item()
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | float | np.integer | np.floating):
        raise decl.error(f"expected a number, got {_show(value)}", node)
    return float(value)


def compare(op: str, a: Any, b: Any, node, decl: Declaration) -> bool:
    """``a op b``: ``in`` tests membership (to 1e-8), ``==``/``!=`` compare element-wise, the rest numbers."""
    if _SCALAR.get(type(a)) and _SCALAR.get(type(b)) and op != "in":  # two plain numbers: no arrays needed
        if op in ("==", "!="):
            same = abs(float(a) - float(b)) <= 1e-08 + 1e-05 * abs(float(b))  # numpy.isclose's tolerance
            return same if op == "==" else not same
        return bool(_ORDER[op](float(a), float(b)))
    if op == "in":
        container = np.asarray(b, dtype=float)
        item = np.asarray(a, dtype=float)
        if container.ndim == 1 and item.ndim == 0:  # numpy.isclose's tolerance, without its overhead
            return bool((np.abs(container - item) <= 1e-08 + 1e-05 * np.abs(item)).any())
        if container.ndim == 2 and item.ndim == 1 and container.shape[1] == item.size:
            return bool(np.isclose(container, item).all(axis=1).any())
        raise decl.error(f"cannot test {_show(a)} in {_show(b)}", node)
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if x.shape != y.shape and x.size != 1 and y.size != 1:
        raise decl.error(f"cannot compare {_show(a)} with {_show(b)}: sizes differ", node)
    if op in ("==", "!="):
        same = bool(np.isclose(x, y).all())
        return same if op == "==" else not same
    if x.size != 1 or y.size != 1:
        raise decl.error(f"'{op}' compares numbers, not vectors", node)
    return bool(_ORDER[op](float(x.reshape(-1)[0]), float(y.reshape(-1)[0])))  # a one-element vector is its element


def _as_index(v: float) -> int:
    if not np.isfinite(v) or v != int(v):
        raise IndexError(f"index {v:g} is not a whole number")
    return int(v)


_SCALAR = {float: True, int: True, np.float64: True}  # types compare() takes as plain numbers
_ARITH = {"+": np.add, "-": np.subtract, "*": np.multiply, "/": np.true_divide, "%": np.mod}
_ORDER = {"<": float.__lt__, "<=": float.__le__, ">": float.__gt__, ">=": float.__ge__}


# ------------------------------------------------------------------------------------------- public API
def evaluate_policy(program: Program, name: str, state: Mapping[str, Any]) -> PolicyResult:
    """The distribution a Policy (or an Option's inner policy) gives in ``state``."""
    ev = _Evaluation(program, state)
    decl = program.declarations.get(name)
    if decl is None or decl.kind not in ("policy", "option"):
        program.get(name, "policy")
    outcomes = ev.run(ev.policy, decl, {})
    return PolicyResult(tuple(outcomes), tuple(ev.trace))


def option_initiates(program: Program, name: str, state: Mapping[str, Any], bindings: dict | None = None) -> bool:
    ev = _Evaluation(program, state)
    return ev.run(ev.option_condition, program.get(name, "option"), "init", dict(bindings or {}))


def option_terminates(program: Program, name: str, state: Mapping[str, Any], bindings: dict | None = None) -> bool:
    ev = _Evaluation(program, state)
    return ev.run(ev.option_condition, program.get(name, "option"), "until", dict(bindings or {}))


def allowed_actions(program: Program, name: str, state: Mapping[str, Any]) -> RestrictionResult:
    """The subset of ``Pi`` an ActionRestriction allows in ``state`` (all of ``Pi`` if nothing fires)."""
    ev = _Evaluation(program, state)
    decl = program.get(name, "restriction")
    allowed = ev.run(ev.restriction, decl)
    return RestrictionResult(allowed, tuple(ev.trace))


def apply_effects(program: Program, names: tuple[str, ...] | list[str], state: Mapping[str, Any]) -> EffectResult:
    """Apply Effects in order; each ``Cost`` statement sees the cost left by the ones before it."""
    ev = _Evaluation(program, state)
    cost = state.get("cost")
    if cost is not None:
        try:
            cost = state_value("cost", cost)
        except ValueError as e:
            raise ev.root.error(str(e)) from None
        if not isinstance(cost, float):
            raise ev.root.error(f"state value 'cost' must be a number, got {_show(cost)}")
    acc = {"cost": cost, "reward": 0.0, "predictions": {}, "terminate": [], "reset": False}
    for name in names:
        ev.run(ev.effect, program.get(name, "effect"), acc)
    return EffectResult(acc["cost"], acc["reward"], acc["predictions"], tuple(acc["terminate"]), acc["reset"],
                        tuple(ev.trace))

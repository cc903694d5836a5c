"""Evaluate grounded programs on a state: policies, options, action restrictions and effects, traced on request.

:class:`Evaluator` walks a grounded program's tree once and turns every declaration into plain Python closures,
so a decision during training re-reads no tree. Called with ``trace=True``, the same closures also record what
they decided and which state values each condition read (:class:`TraceEntry`), as ``piprl program explain``
prints it. There is one implementation of the language's meaning: tracing only adds notes.

The functions at the end (:func:`evaluate_policy`, :func:`allowed_actions`, :func:`apply_effects`,
:func:`option_initiates`, :func:`option_terminates`) compile and evaluate once, with a trace, for callers that
evaluate a program a few times; a training loop builds one :class:`Evaluator` and keeps it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from lark import Tree

from piprl.programs.builtins import BUILTINS
from piprl.programs.errors import ProgramError
from piprl.programs.program import Declaration, Program
from piprl.programs.values import (
    ARITH,
    MAX_ACTIONS,
    MAX_VECTOR,
    arith,
    as_index,
    compare,
    finite,
    number,
    show,
    state_value,
    truth,
)

OutcomeKind = Literal["action", "option", "external"]
MAX_NESTING = 50  # declarations executing or computing one another within one evaluation


# ------------------------------------------------------------------------------------------------ results
@dataclass(frozen=True)
class TraceEntry:
    """One step of an evaluation: where, what was decided, and the state values it read."""

    declaration: str
    line: int | None
    text: str
    values: dict[str, Any] = field(default_factory=dict)

    def render(self) -> str:
        used = ", ".join(f"{k} = {show(v)}" for k, v in self.values.items())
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
    trace: tuple[TraceEntry, ...] = ()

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
    trace: tuple[TraceEntry, ...] = ()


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
    trace: tuple[TraceEntry, ...] = ()


# ------------------------------------------------------------------------------------ one evaluation
class _Context:
    """One evaluation: the state, the declarations' values so far, the nesting depth, and (when traced) the
    trace and the state values the condition being judged has read."""

    __slots__ = ("depth", "memo", "reads", "state", "trace")

    def __init__(self, state: Mapping[str, Any], trace: bool):
        self.state, self.memo, self.depth = state, {}, 0
        self.trace: list[TraceEntry] | None = [] if trace else None
        self.reads: dict[str, Any] | None = None

    def note(self, decl: Declaration, node, text: str, values: dict | None = None) -> None:
        line = getattr(getattr(node, "meta", None), "line", None)
        self.trace.append(TraceEntry(decl.name, line, text, dict(values or {})))

    def enter(self, decl: Declaration) -> None:
        if self.depth > MAX_NESTING:
            raise decl.error(f"declarations nest more than {MAX_NESTING} deep", decl.node)
        self.depth += 1


def _judged(ctx: _Context, expr, env: dict) -> tuple[Any, dict]:
    """Evaluate a condition, collecting the state values and declarations it read (traced evaluations only)."""
    outer, ctx.reads = ctx.reads, {}
    try:
        value = expr(ctx, env)
    finally:
        reads, ctx.reads = ctx.reads, outer
        if outer is not None:
            outer.update(reads)
    return value, reads


Expr = Callable[[_Context, dict], Any]


class Evaluator:
    """A grounded program compiled to closures.

    ``policy``, ``allowed``, ``effects`` and ``condition`` evaluate one declaration on one state; each takes
    ``trace=True`` to record the evaluation in its result. Every failure is a :class:`ProgramError` located at
    the declaration (and, where known, the line and column) that failed.
    """

    def __init__(self, program: Program):
        self.program = program
        self._values: dict[str, Expr] = {}  # Constants, Features, … by name
        self._policies: dict[str, Callable] = {}
        self._restrictions: dict[str, Callable] = {}
        self._effects: dict[str, Callable] = {}
        self._conditions: dict[tuple[str, str], Callable] = {}
        for d in program.declarations.values():
            if d.kind in ("policy", "option"):
                self._policies[d.name] = self._policy(d)
            elif d.kind == "restriction":
                self._restrictions[d.name] = self._restriction(d)
            elif d.kind == "effect":
                self._effects[d.name] = self._effect(d)
            else:
                self._values[d.name] = self._expr(d.node.children[1], d)
        self._root = Declaration("program", "<program>", Tree("program", []),
                                 program.files[0] if program.files else "<string>", ())

    # ------------------------------------------------------------------------------ public
    def policy(self, name: str, state: Mapping[str, Any], trace: bool = False) -> PolicyResult:
        """The distribution a Policy (or an Option's inner policy) gives in ``state``."""
        ctx = self._context(state, trace)
        decl = self.program.declarations.get(name)
        if decl is None or decl.kind not in ("policy", "option"):
            self.program.get(name, "policy")
        outcomes = self._guarded(lambda c: self._policies[name](c, {}) or [], ctx, decl)
        return PolicyResult(tuple(outcomes), tuple(ctx.trace or ()))

    def allowed(self, name: str, state: Mapping[str, Any], trace: bool = False) -> RestrictionResult:
        """The subset of ``Pi`` an ActionRestriction allows in ``state`` (all of ``Pi`` if nothing fires)."""
        ctx = self._context(state, trace)
        decl = self.program.get(name, "restriction")
        allowed = self._guarded(lambda c: self._restrict(name, c), ctx, decl)
        return RestrictionResult(allowed, tuple(ctx.trace or ()))

    def effects(self, names: tuple[str, ...] | list[str], state: Mapping[str, Any],
                trace: bool = False) -> EffectResult:
        """Apply Effects in order; each ``Cost`` statement sees the cost left by the ones before it."""
        ctx = self._context(state, trace)
        cost = state.get("cost")
        if cost is not None:
            try:
                cost = state_value("cost", cost)
            except ValueError as e:
                raise self._root.error(str(e)) from None
            if not isinstance(cost, float):
                raise self._root.error(f"state value 'cost' must be a number, got {show(cost)}")
        acc = {"cost": cost, "reward": 0.0, "predictions": {}, "terminate": [], "reset": False}
        for n in names:
            decl = self.program.get(n, "effect")
            self._guarded(lambda c, n=n: self._effects[n](c, {}, acc), ctx, decl)
        return EffectResult(acc["cost"], acc["reward"], acc["predictions"], tuple(acc["terminate"]), acc["reset"],
                            tuple(ctx.trace or ()))

    def condition(self, name: str, which: Literal["init", "until"], state: Mapping[str, Any],
                  bindings: Mapping[str, Any] | None = None) -> bool:
        """Whether Option ``name`` may start (``which="init"``) or must stop (``"until"``) in ``state``."""
        ctx = self._context(state, False)
        decl = self.program.get(name, "option")
        return self._guarded(lambda c: self._conditions[(name, which)](c, dict(bindings or {})), ctx, decl)

    # ---------------------------------------------------------------------------- plumbing
    def _context(self, state, trace: bool) -> _Context:
        if not isinstance(state, Mapping):
            raise ProgramError(f"the state must map names to values, got a {type(state).__name__}",
                               self._root.file)
        return _Context(state, trace)

    @staticmethod
    def _guarded(fn, ctx: _Context, decl: Declaration):
        """``fn(ctx)``, its arithmetic and indexing failures located at ``decl`` (the closures below it have
        unwound by the time they arrive here)."""
        try:
            with np.errstate(all="ignore"):
                return fn(ctx)
        except ProgramError:
            raise
        except RecursionError:
            raise decl.error("the program is nested too deeply to evaluate", decl.node) from None
        except (ValueError, TypeError, IndexError, ZeroDivisionError, OverflowError, KeyError) as e:
            raise decl.error(f"cannot evaluate: {e}", decl.node) from None

    def _restrict(self, name: str, ctx: _Context) -> np.ndarray:
        key = f"#{name}"
        if key not in ctx.memo:
            ctx.memo[key] = self._restrictions[name](ctx)
        return ctx.memo[key]

    # -------------------------------------------------------------------------- expressions
    def _lookup(self, name: str, node, decl: Declaration) -> Expr:
        program = self.program
        declared = name in program.declarations
        term = program.vocabulary.get(name)

        def lookup(ctx: _Context, env: dict):
            if name in env:
                return env[name]
            if declared:
                if name not in ctx.memo:
                    d = program.declarations[name]
                    ctx.enter(d)
                    outer, ctx.reads = ctx.reads, None  # a trace names the feature, not what it reads
                    try:
                        ctx.memo[name] = self._values[name](ctx, {})
                    finally:
                        ctx.reads = outer
                        ctx.depth -= 1
                value = ctx.memo[name]
            else:
                key = ("state", name)  # a state value is checked once per evaluation, however often it is read
                if key not in ctx.memo:
                    raw = ctx.state.get(name)
                    if raw is None:
                        raise decl.error(f"the state has no value for {name!r}"
                                         + (f" ({term.description})" if term else ""), node)
                    try:
                        ctx.memo[key] = state_value(name, raw)
                    except ValueError as e:
                        raise decl.error(str(e), node) from None
                value = ctx.memo[key]
            if ctx.reads is not None:
                ctx.reads[name] = value
            return value
        return lookup

    def _expr(self, node: Tree, decl: Declaration) -> Expr:
        what, ch = node.data, node.children
        err = decl.error
        if what == "number":
            v = float(ch[0])
            return lambda c, e: v
        if what in ("true", "false"):
            v = what == "true"
            return lambda c, e: v
        if what == "name":
            return self._lookup(str(ch[0]), node, decl)
        if what == "state":
            return self._lookup("S", node, decl)
        if what == "paren":
            return self._expr(ch[0], decl)
        if what == "neg":
            inner = self._expr(ch[0], decl)
            return lambda c, e: -arith(inner(c, e), node, decl)
        if what == "vector":
            items = [self._expr(x, decl) for x in ch]

            def vector(c, e):
                vals = [f(c, e) for f in items]
                if sum(np.size(i) for i in vals) > MAX_VECTOR:
                    raise err(f"a vector of more than {MAX_VECTOR} elements", node)
                return _guard(lambda: np.array([np.asarray(i, dtype=float) for i in vals], dtype=float), decl)
            return vector
        if what in ("sum", "product"):
            first = self._expr(ch[0], decl)
            rest = [(str(op), self._expr(rhs, decl), rhs) for op, rhs in zip(ch[1::2], ch[2::2], strict=True)]

            def fold(c, e):
                acc = arith(first(c, e), ch[0], decl)
                for op, f, rhs in rest:
                    right = arith(f(c, e), rhs, decl)
                    if op in ("/", "%") and np.any(np.asarray(right, dtype=float) == 0):
                        raise err("division by zero", rhs)
                    acc = finite(_guard(lambda a=acc, b=right, o=op: ARITH[o](a, b), decl), node, decl)
                return acc
            return fold
        if what == "comparison":
            operands = [self._expr(x, decl) for x in ch[0::2]]
            ops = [str(op) for op in ch[1::2]]

            def comparison(c, e):
                vals = [f(c, e) for f in operands]
                return all(compare(op, a, b, node, decl) for op, a, b in zip(ops, vals[:-1], vals[1:], strict=True))
            return comparison
        if what in ("and_expr", "or_expr"):
            parts = [(self._expr(x, decl), x) for x in ch]
            if what == "and_expr":
                return lambda c, e: all(truth(f(c, e), x, decl) for f, x in parts)
            return lambda c, e: any(truth(f(c, e), x, decl) for f, x in parts)
        if what == "not_":
            inner = self._expr(ch[0], decl)
            return lambda c, e: not truth(inner(c, e), ch[0], decl)
        if what == "index":
            vec, idx = self._expr(ch[0], decl), self._expr(ch[1], decl)

            def index(c, e):
                v, i = vec(c, e), number(idx(c, e), ch[1], decl)
                return _guard(lambda: np.asarray(v, dtype=float)[as_index(i)], decl)
            return index
        if what == "slice":
            vec = self._expr(ch[0], decl)
            bounds = [(b.data, self._expr(b.children[0], decl), b) for b in ch[1:]]

            def slice_(c, e):
                v = vec(c, e)
                lim = {kind: as_index(number(f(c, e), b, decl)) for kind, f, b in bounds}
                return _guard(lambda: np.asarray(v, dtype=float)[lim.get("lower"):lim.get("upper")], decl)
            return slice_
        if what == "call":
            fn, args = BUILTINS[str(ch[0])], [self._expr(x, decl) for x in ch[1:]]

            def call(c, e):
                vals = [f(c, e) for f in args]
                return finite(_guard(lambda: fn(*vals), decl), node, decl)
            return call
        if what == "size":
            name = str(ch[1])

            def size(c, e):
                outer, c.reads = c.reads, None  # the condition read the restriction's size, not its inputs
                try:
                    n = float(len(self._restrict(name, c)))
                finally:
                    c.reads = outer
                if outer is not None:
                    outer[f"#{name}"] = n
                return n
            return size
        if what == "policy_prob":
            name = str(ch[0])
            probs_of, actions_of = self._lookup(name, node, decl), self._lookup("Pi", node, decl)
            of = ch[1]
            named = self.program.declarations.get(str(of.children[0])) if of.data == "name" else None
            if named is not None and named.kind == "restriction":
                restriction = str(of.children[0])

                def policy_mass(c, e):  # P(policy)(restriction): the probability of an angle the restriction allows
                    probs = np.asarray(probs_of(c, {}), dtype=float)
                    actions = np.asarray(actions_of(c, {}), dtype=float)
                    if probs.shape != actions.shape:
                        raise err(f"P({name})({restriction}): {name}'s probabilities do not match Pi", node)
                    outer, c.reads = c.reads, None
                    try:
                        allowed = self._restrict(restriction, c)
                    finally:
                        c.reads = outer
                    mass = float(probs[np.isclose(actions[:, None], np.asarray(allowed, float)[None, :]).any(1)].sum())
                    if outer is not None:
                        outer[f"P({name})({restriction})"] = mass
                    return mass
                return policy_mass
            angle = self._expr(of, decl)

            def policy_prob(c, e):
                a = angle(c, e)
                probs = np.asarray(probs_of(c, {}), dtype=float)
                actions = np.asarray(actions_of(c, {}), dtype=float)
                hit = np.flatnonzero(np.isclose(actions, number(a, node, decl)))
                if probs.shape != actions.shape or hit.size == 0:
                    raise err(f"P({name})({show(a)}): the angle is not in Pi, or {name}'s probabilities do not "
                              "match Pi", node)
                return float(probs[hit[0]])
            return policy_prob
        raise err(f"cannot evaluate {what}", node)  # pragma: no cover - the grammar has no other nodes

    def _judge(self, node: Tree, decl: Declaration, text: str) -> Callable[[_Context, dict], bool]:
        """A condition as a truth value; traced, it notes ``text → True/False`` with the values it read."""
        expr = self._expr(node, decl)

        def judge(ctx, env):
            if ctx.trace is None:
                return truth(expr(ctx, env), node, decl)
            value, reads = _judged(ctx, expr, env)
            ok = truth(value, node, decl)
            ctx.note(decl, node, f"{text} → {ok}", reads)
            return ok
        return judge

    # ---------------------------------------------------------------------------- policies
    def _policy(self, decl: Declaration):
        body = decl.node.children[2] if decl.kind == "option" else decl.node.children[1]
        if decl.kind == "option":
            for which, node in (("init", decl.node.children[1]), ("until", decl.node.children[3])):
                judge = self._judge(node, decl, f"{which} {_source(decl, node).removeprefix(which).strip()}")
                self._conditions[(decl.name, which)] = self._entered(judge, decl)
        block = self._policy_block(body, decl)
        return self._entered(lambda ctx, env: block(ctx, dict(env)) or [], decl)

    @staticmethod
    def _entered(fn, decl: Declaration):
        """``fn(ctx, *args)`` evaluated one declaration deeper: a Policy, an Effect, an Option's condition."""
        def entered(ctx, *args):
            ctx.enter(decl)
            try:
                return fn(ctx, *args)
            finally:
                ctx.depth -= 1
        return entered

    def _policy_block(self, block: Tree, decl: Declaration):
        statements = [self._policy_statement(st, decl) for st in block.children]

        def run(ctx, env):
            for st in statements:
                out = st(ctx, env)
                if out is not None:
                    return out
            return None
        return run

    def _branch(self, st: Tree, decl: Declaration, compile_block):
        """The block an if/elif/else statement picks (or None); traced, each condition judged is noted."""
        clauses = [(st.children[0], st.children[1])] + [
            (c.children[0], c.children[1]) if c.data == "elif_clause" else (None, c.children[0])
            for c in st.children[2:]]
        compiled = []
        for cond, blk in clauses:
            text = None if cond is None else \
                f"if {_source(decl, cond).split(':')[0].removeprefix('if ').removeprefix('elif ')}"
            compiled.append((None if cond is None else self._judge(cond, decl, text), compile_block(blk, decl)))

        def branch(ctx, env):
            for judge, blk in compiled:
                if judge is None:
                    if ctx.trace is not None:
                        ctx.note(decl, st, "else")
                    return blk
                if judge(ctx, env):
                    return blk
            return None
        return branch

    def _policy_statement(self, st: Tree, decl: Declaration):
        if st.data == "assign":
            name, value = str(st.children[0]), self._expr(st.children[1], decl)

            def assign(ctx, env):
                env[name] = v = value(ctx, env)
                if ctx.trace is not None:
                    ctx.note(decl, st, f"{name} := {show(v)}")
            return assign
        if st.data == "if_stmt":
            branch = self._branch(st, decl, self._policy_block)

            def if_stmt(ctx, env):
                blk = branch(ctx, env)
                return None if blk is None else blk(ctx, env)
            return if_stmt
        if st.data == "execute":
            return self._execute(st, decl)
        if st.data == "choice":
            return self._choice(st, decl)
        raise decl.error(f"unexpected {st.data} in a policy", st)  # pragma: no cover - grounding refuses it

    def _choice(self, st: Tree, decl: Declaration):
        alts = []
        for alt in st.children:
            prob_node = alt.children[1] if alt.data == "inline_alternative" else alt.children[0]
            body = (self._policy_statement(alt.children[0], decl) if alt.data == "inline_alternative"
                    else self._policy_block(alt.children[1], decl))
            alts.append((self._expr(prob_node.children[-1], decl), prob_node, body, alt))

        def choice(ctx, env):
            weighted = []
            for prob, prob_node, body, alt in alts:
                p = number(prob(ctx, env), prob_node, decl)
                if not 0 < p <= 1:
                    raise decl.error(f"a probability must lie in (0, 1], got {p:g}", prob_node)
                sub = body(ctx, dict(env))
                if not sub:
                    raise decl.error("this alternative chooses no action", alt)
                weighted.append((p, sub))
            total = sum(p for p, _ in weighted)
            if ctx.trace is not None:
                ctx.note(decl, st, f"probabilistic choice of {len(weighted)} alternatives (P sums to {total:.4g}, "
                                   "normalised)")
            return [Outcome(o.probability * p / total, o.kind, o.name, o.value, o.bindings, o.restriction, o.effects)
                    for p, sub in weighted for o in sub]
        return choice

    def _execute(self, st: Tree, decl: Declaration):
        name = str(st.children[0])
        d = self.program.declarations.get(name)
        if d is None:  # a framework policy
            restriction = next((str(c.children[0]) for c in st.children[1:] if c.data == "restricted"), None)
            effects = next((tuple(map(str, c.children)) for c in st.children[1:] if c.data == "affected"), ())
            text = (f"Execute {name}" + (f" restricted by {restriction}" if restriction else "")
                    + (f" affected by {', '.join(effects)}" if effects else ""))

            def external(ctx, env):
                if ctx.trace is not None:
                    ctx.note(decl, st, text)
                return [Outcome(1.0, "external", name, None, dict(env), restriction, effects)]
            return external
        if d.kind == "action":
            value_of = self._lookup(name, st, decl)

            def action(ctx, env):
                value = value_of(ctx, {})
                if ctx.trace is not None:
                    ctx.note(decl, st, f"Execute {name} (= {show(value)})")
                return [Outcome(1.0, "action", name, value, dict(env))]
            return action
        if d.kind == "option":
            def option(ctx, env):
                if not self._conditions[(name, "init")](ctx, dict(env)):
                    if ctx.trace is not None:
                        ctx.note(decl, st, f"Option {name} cannot initiate here")
                    return None
                if ctx.trace is not None:
                    ctx.note(decl, st, f"Execute Option {name}"
                             + (f" with {', '.join(f'{k} = {show(v)}' for k, v in env.items())}" if env else ""))
                return [Outcome(1.0, "option", name, None, dict(env))]
            return option

        def policy(ctx, env):
            if ctx.trace is not None:
                ctx.note(decl, st, f"Execute Policy {name}")
            return self._policies[name](ctx, env) or None
        return policy

    # ------------------------------------------------------------------------ restrictions
    def _statements(self, block: Tree, decl: Declaration, compile_block) -> list[tuple]:
        """A restriction's or an effect's statements as ``(kind, a, b, node)``, ``a`` and ``b`` their compiled
        parts (grounding has checked which kinds each may hold)."""
        statements = []
        for st in block.children:
            kind = st.data
            if kind == "assign":
                statements.append((kind, str(st.children[0]), self._expr(st.children[1], decl), st))
            elif kind == "if_stmt":
                statements.append((kind, self._branch(st, decl, compile_block), None, st))
            elif kind == "prediction":
                target = "S" if len(st.children) == 1 else str(st.children[0])
                statements.append((kind, target, self._expr(st.children[-1], decl), st))
            elif kind == "terminate":
                statements.append((kind, str(st.children[0]), len(st.children) > 1, st))
            else:  # Return, Restrict, Reward and Cost: one expression
                statements.append((kind, self._expr(st.children[0], decl), None, st))
        return statements

    def _restriction(self, decl: Declaration):
        block = self._restriction_block(decl.node.children[1], decl)
        actions_of = self._lookup("Pi", decl.node, decl)

        def restriction(ctx: _Context) -> np.ndarray:
            actions = np.asarray(actions_of(ctx, {}), dtype=float)
            if actions.ndim != 1 or actions.size > MAX_ACTIONS:
                raise decl.error(f"the action set Pi must be a vector of at most {MAX_ACTIONS} actions, "
                                 f"got shape {actions.shape}", decl.node)
            ctx.enter(decl)
            try:
                removed: list[float] = []
                result = block(ctx, {}, actions, removed)
                if result is None:
                    result = actions[~np.isin(actions, removed)]
                if ctx.trace is not None:
                    ctx.note(decl, decl.node, f"allowed {show(result)} ({len(result)} of {len(actions)})")
                return result
            finally:
                ctx.depth -= 1
        return restriction

    def _restriction_block(self, block: Tree, decl: Declaration):
        def step(ctx, env, kind, a, b, st, actions, removed):
            if kind == "restrict":
                removed.extend(np.ravel(np.asarray(a(ctx, env), dtype=float)).tolist())
                if ctx.trace is not None:
                    ctx.note(decl, st, f"Restrict {show(np.asarray(removed))}")
                return None
            mask = [truth(a(ctx, {**env, "angle": x}), st.children[0], decl) for x in actions]  # Return
            keep = actions[np.asarray(mask, dtype=bool)]
            return keep[~np.isin(keep, removed)]
        return _runner(self._statements(block, decl, self._restriction_block), step)

    # ----------------------------------------------------------------------------- effects
    def _effect(self, decl: Declaration):
        return self._entered(self._effect_block(decl.node.children[1], decl), decl)

    def _effect_block(self, block: Tree, decl: Declaration):
        def step(ctx, env, kind, a, b, st, acc):
            traced = ctx.trace is not None
            if kind == "reward":
                acc["reward"] += number(a(ctx, env), st, decl)
                if traced:
                    ctx.note(decl, st, f"Reward → total {show(acc['reward'])}")
            elif kind == "cost":
                before, scope = acc["cost"], {**env, "cost": acc["cost"]}
                value, reads = _judged(ctx, a, scope) if traced else (a(ctx, scope), None)
                acc["cost"] = number(value, st, decl)
                if traced:
                    ctx.note(decl, st, f"Cost {show(before)} → {show(acc['cost'])}", reads)
            elif kind == "prediction":
                acc["predictions"][a] = b(ctx, env)
                if traced:
                    ctx.note(decl, st, f"{a}' -> {show(acc['predictions'][a])}")
            else:
                acc["terminate"].append(a)
                acc["reset"] = acc["reset"] or b
                if traced:
                    ctx.note(decl, st, f"Terminate {a}" + (" and reset" if b else ""))
        return _runner(self._statements(block, decl, self._effect_block), step)


def _runner(statements: list[tuple], step):
    """A compiled block: assignments and branches run here, every other statement through
    ``step(ctx, env, kind, a, b, node, *args)``; the first value that is not None ends the block and is its value
    (a restriction's Return; effects return nothing and run to the end)."""
    def run(ctx, env, *args):
        for kind, a, b, st in statements:
            if kind == "assign":
                env[a] = b(ctx, env)
                continue
            if kind == "if_stmt":
                branch = a(ctx, env)  # the block of the first true condition, or None
                out = branch(ctx, env, *args) if branch is not None else None
            else:
                out = step(ctx, env, kind, a, b, st, *args)
            if out is not None:
                return out
        return None
    return run


def _source(decl: Declaration, node) -> str:
    """The source line ``node`` starts on, for a trace (the declaration's name if it is not known)."""
    line = getattr(getattr(node, "meta", None), "line", None)
    return decl.lines[line - 1].strip() if line and 0 < line <= len(decl.lines) else decl.name


def _guard(fn, decl: Declaration):
    try:
        return fn()
    except ProgramError:
        raise
    except (ValueError, TypeError, IndexError, ZeroDivisionError, OverflowError, KeyError) as e:
        raise decl.error(f"cannot evaluate: {e}", decl.node) from None


# ------------------------------------------------------------------------------ one-off evaluations, traced
def evaluate_policy(program: Program, name: str, state: Mapping[str, Any]) -> PolicyResult:
    """The distribution a Policy (or an Option's inner policy) gives in ``state``, with its trace."""
    return Evaluator(program).policy(name, state, trace=True)


def allowed_actions(program: Program, name: str, state: Mapping[str, Any]) -> RestrictionResult:
    """The subset of ``Pi`` an ActionRestriction allows in ``state``, with its trace."""
    return Evaluator(program).allowed(name, state, trace=True)


def apply_effects(program: Program, names: tuple[str, ...] | list[str], state: Mapping[str, Any]) -> EffectResult:
    """Effects applied in order to ``state``, with their trace."""
    return Evaluator(program).effects(names, state, trace=True)


def option_initiates(program: Program, name: str, state: Mapping[str, Any], bindings: dict | None = None) -> bool:
    """Whether Option ``name`` may start in ``state``."""
    return Evaluator(program).condition(name, "init", state, bindings)


def option_terminates(program: Program, name: str, state: Mapping[str, Any], bindings: dict | None = None) -> bool:
    """Whether Option ``name`` must stop in ``state``."""
    return Evaluator(program).condition(name, "until", state, bindings)

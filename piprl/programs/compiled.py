"""Programs compiled once to plain Python closures: the interpreter's decisions without its trace, for training.

:func:`compile_program` walks the grounded tree once and returns closures that compute exactly what
:mod:`piprl.programs.runtime` computes (outcomes, allowed sets, effects, and the same errors), without
re-reading the tree or recording a trace at every evaluation. ``piprl program explain`` keeps the tracing
interpreter; a test checks that both agree decision for decision on recorded episodes.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from lark import Tree

from piprl.programs.builtins import BUILTINS
from piprl.programs.errors import ProgramError
from piprl.programs.program import Declaration, Program
from piprl.programs.runtime import _ARITH, MAX_ACTIONS, MAX_VECTOR, EffectResult, Outcome, _as_index, _show, state_value
from piprl.programs.runtime import arith as _arith
from piprl.programs.runtime import compare as _compare
from piprl.programs.runtime import finite as _finite
from piprl.programs.runtime import number as _number
from piprl.programs.runtime import truth as _truth

Expr = Callable[["_Context", dict], Any]


class _Context:
    """One evaluation: the state, the values of declarations computed so far, the nesting depth."""

    __slots__ = ("depth", "memo", "state")

    def __init__(self, state: Mapping[str, Any]):
        self.state, self.memo, self.depth = state, {}, 0


class CompiledProgram:
    """A grounded program as closures: ``policy``, ``allowed`` and ``effects`` mirror the runtime's
    ``evaluate_policy``, ``allowed_actions`` and ``apply_effects`` (without traces)."""

    def __init__(self, program: Program):
        self.program = program
        self._values: dict[str, Expr] = {}  # Constants, Features, … by name
        self._policies: dict[str, Callable] = {}
        self._restrictions: dict[str, Callable] = {}
        self._effects: dict[str, Callable] = {}
        self._conditions: dict[tuple[str, str], Expr] = {}
        for d in program.declarations.values():
            if d.kind in ("policy", "option"):
                self._policies[d.name] = self._policy(d)
            elif d.kind == "restriction":
                self._restrictions[d.name] = self._restriction(d)
            elif d.kind == "effect":
                self._effects[d.name] = self._effect(d)
            else:
                self._values[d.name] = self._expr(d.node.children[1], d)

    # ------------------------------------------------------------------------------ public
    def policy(self, name: str, state: Mapping[str, Any]) -> tuple[Outcome, ...]:
        """The outcomes ``evaluate_policy(program, name, state)`` gives."""
        decl = self.program.declarations.get(name)
        if decl is None or decl.kind not in ("policy", "option"):
            self.program.get(name, "policy")
        return tuple(self._run(lambda c: self._policies[name](c, {}) or [], state, decl))

    def allowed(self, name: str, state: Mapping[str, Any]) -> np.ndarray:
        """The allowed angles ``allowed_actions(program, name, state)`` gives."""
        decl = self.program.get(name, "restriction")
        return self._run(lambda c: self._restrict(name, c), state, decl)

    def effects(self, names, state: Mapping[str, Any]) -> EffectResult:
        """What ``apply_effects(program, names, state)`` gives (with an empty trace)."""
        root = _root(self.program)
        cost = state.get("cost")
        if cost is not None:
            try:
                cost = state_value("cost", cost)
            except ValueError as e:
                raise root.error(str(e)) from None
            if not isinstance(cost, float):
                raise root.error(f"state value 'cost' must be a number, got {_show(cost)}")
        acc = {"cost": cost, "reward": 0.0, "predictions": {}, "terminate": [], "reset": False}
        ctx = _Context(_checked(self.program, state))
        for n in names:
            decl = self.program.get(n, "effect")
            self._guarded(lambda c, n=n: self._effects[n](c, {}, acc), ctx, decl)
        return EffectResult(acc["cost"], acc["reward"], acc["predictions"], tuple(acc["terminate"]), acc["reset"], ())

    # ---------------------------------------------------------------------------- plumbing
    def _run(self, fn, state, decl):
        return self._guarded(fn, _Context(_checked(self.program, state)), decl)

    @staticmethod
    def _guarded(fn, ctx: _Context, decl: Declaration):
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
                    _enter(ctx, d)
                    try:
                        ctx.memo[name] = self._values[name](ctx, {})
                    finally:
                        ctx.depth -= 1
                return ctx.memo[name]
            key = ("state", name)  # a state value is checked once per evaluation, however often it is read
            if key in ctx.memo:
                return ctx.memo[key]
            raw = ctx.state.get(name)
            if raw is None:
                raise decl.error(f"the state has no value for {name!r}" + (f" ({term.description})" if term else ""),
                                 node)
            try:
                ctx.memo[key] = state_value(name, raw)
            except ValueError as e:
                raise decl.error(str(e), node) from None
            return ctx.memo[key]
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
            return lambda c, e: -_arith(inner(c, e), node, decl)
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
                acc = _arith(first(c, e), ch[0], decl)
                for op, f, rhs in rest:
                    right = _arith(f(c, e), rhs, decl)
                    if op in ("/", "%") and np.any(np.asarray(right, dtype=float) == 0):
                        raise err("division by zero", rhs)
                    acc = _finite(_guard(lambda a=acc, b=right, o=op: _ARITH[o](a, b), decl), node, decl)
                return acc
            return fold
        if what == "comparison":
            operands = [self._expr(x, decl) for x in ch[0::2]]
            ops = [str(op) for op in ch[1::2]]

            def comparison(c, e):
                vals = [f(c, e) for f in operands]
                return all(_compare(op, a, b, node, decl) for op, a, b in zip(ops, vals[:-1], vals[1:], strict=True))
            return comparison
        if what in ("and_expr", "or_expr"):
            parts = [(self._expr(x, decl), x) for x in ch]
            if what == "and_expr":
                return lambda c, e: all(_truth(f(c, e), x, decl) for f, x in parts)
            return lambda c, e: any(_truth(f(c, e), x, decl) for f, x in parts)
        if what == "not_":
            inner = self._expr(ch[0], decl)
            return lambda c, e: not _truth(inner(c, e), ch[0], decl)
        if what == "index":
            vec, idx = self._expr(ch[0], decl), self._expr(ch[1], decl)

            def index(c, e):
                v, i = vec(c, e), _number(idx(c, e), ch[1], decl)
                return _guard(lambda: np.asarray(v, dtype=float)[_as_index(i)], decl)
            return index
        if what == "slice":
            vec = self._expr(ch[0], decl)
            bounds = [(b.data, self._expr(b.children[0], decl), b) for b in ch[1:]]

            def slice_(c, e):
                v = vec(c, e)
                lim = {kind: _as_index(_number(f(c, e), b, decl)) for kind, f, b in bounds}
                return _guard(lambda: np.asarray(v, dtype=float)[lim.get("lower"):lim.get("upper")], decl)
            return slice_
        if what == "call":
            fn, args = BUILTINS[str(ch[0])], [self._expr(x, decl) for x in ch[1:]]

            def call(c, e):
                vals = [f(c, e) for f in args]
                return _finite(_guard(lambda: fn(*vals), decl), node, decl)
            return call
        if what == "size":
            name = str(ch[1])
            return lambda c, e: float(len(self._restrict(name, c)))
        if what == "policy_prob":
            name, angle = str(ch[0]), self._expr(ch[1], decl)
            probs_of, actions_of = self._lookup(name, node, decl), self._lookup("Pi", node, decl)

            def policy_prob(c, e):
                probs = np.asarray(probs_of(c, {}), dtype=float)
                actions = np.asarray(actions_of(c, {}), dtype=float)
                a = angle(c, e)
                hit = np.flatnonzero(np.isclose(actions, _number(a, node, decl)))
                if probs.shape != actions.shape or hit.size == 0:
                    raise err(f"P({name})({_show(a)}): the angle is not in Pi, or {name}'s probabilities do not "
                              "match Pi", node)
                return float(probs[hit[0]])
            return policy_prob
        raise err(f"cannot evaluate {what}", node)  # pragma: no cover - the grammar has no other nodes

    # ---------------------------------------------------------------------------- policies
    def _policy(self, decl: Declaration):
        body = decl.node.children[2] if decl.kind == "option" else decl.node.children[1]
        if decl.kind == "option":
            for which, node in (("init", decl.node.children[1]), ("until", decl.node.children[3])):
                self._conditions[(decl.name, which)] = self._expr(node, decl)
        block = self._policy_block(body, decl)

        def policy(ctx: _Context, env: dict):
            _enter(ctx, decl)
            try:
                return block(ctx, dict(env)) or []
            finally:
                ctx.depth -= 1
        return policy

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
        clauses = [(st.children[0], st.children[1])] + [
            (c.children[0], c.children[1]) if c.data == "elif_clause" else (None, c.children[0])
            for c in st.children[2:]]
        compiled = [(None if cond is None else (self._expr(cond, decl), cond), compile_block(blk, decl))
                    for cond, blk in clauses]

        def branch(ctx, env):
            for cond, blk in compiled:
                if cond is None or _truth(cond[0](ctx, env), cond[1], decl):
                    return blk
            return None
        return branch

    def _policy_statement(self, st: Tree, decl: Declaration):
        if st.data == "assign":
            name, value = str(st.children[0]), self._expr(st.children[1], decl)

            def assign(ctx, env):
                env[name] = value(ctx, env)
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
                p = _number(prob(ctx, env), prob_node, decl)
                if not 0 < p <= 1:
                    raise decl.error(f"a probability must lie in (0, 1], got {p:g}", prob_node)
                sub = body(ctx, dict(env))
                if not sub:
                    raise decl.error("this alternative chooses no action", alt)
                weighted.append((p, sub))
            total = sum(p for p, _ in weighted)
            return [Outcome(o.probability * p / total, o.kind, o.name, o.value, o.bindings, o.restriction, o.effects)
                    for p, sub in weighted for o in sub]
        return choice

    def _execute(self, st: Tree, decl: Declaration):
        name = str(st.children[0])
        d = self.program.declarations.get(name)
        if d is None:  # a framework policy
            restriction = next((str(c.children[0]) for c in st.children[1:] if c.data == "restricted"), None)
            effects = next((tuple(map(str, c.children)) for c in st.children[1:] if c.data == "affected"), ())
            return lambda ctx, env: [Outcome(1.0, "external", name, None, dict(env), restriction, effects)]
        if d.kind == "action":
            value = self._lookup(name, st, decl)
            return lambda ctx, env: [Outcome(1.0, "action", name, value(ctx, {}), dict(env))]
        if d.kind == "option":
            def option(ctx, env):
                init = self._conditions[(name, "init")]
                _enter(ctx, d)
                try:
                    ok = _truth(init(ctx, dict(env)), d.node.children[1], d)
                finally:
                    ctx.depth -= 1
                return [Outcome(1.0, "option", name, None, dict(env))] if ok else None
            return option

        def policy(ctx, env):
            return self._policies[name](ctx, env) or None
        return policy

    # ------------------------------------------------------------------------ restrictions
    def _restriction(self, decl: Declaration):
        block = self._restriction_block(decl.node.children[1], decl)
        actions_of = self._lookup("Pi", decl.node, decl)

        def restriction(ctx: _Context) -> np.ndarray:
            actions = np.asarray(actions_of(ctx, {}), dtype=float)
            if actions.ndim != 1 or actions.size > MAX_ACTIONS:
                raise decl.error(f"the action set Pi must be a vector of at most {MAX_ACTIONS} actions, "
                                 f"got shape {actions.shape}", decl.node)
            _enter(ctx, decl)
            try:
                removed: list[float] = []
                result = block(ctx, {}, actions, removed)
                return actions[~np.isin(actions, removed)] if result is None else result
            finally:
                ctx.depth -= 1
        return restriction

    def _restriction_block(self, block: Tree, decl: Declaration):
        statements = []
        for st in block.children:
            if st.data == "assign":
                statements.append(("assign", str(st.children[0]), self._expr(st.children[1], decl)))
            elif st.data == "if_stmt":
                statements.append(("if", self._branch(st, decl, self._restriction_block), None))
            elif st.data == "restrict":
                statements.append(("restrict", self._expr(st.children[0], decl), None))
            elif st.data == "ret":
                statements.append(("ret", self._expr(st.children[0], decl), st.children[0]))

        def run(ctx, env, actions, removed):
            for kind, a, b in statements:
                if kind == "assign":
                    env[a] = b(ctx, env)
                elif kind == "if":
                    chosen = a(ctx, env)
                    if chosen is not None:
                        out = chosen(ctx, env, actions, removed)
                        if out is not None:
                            return out
                elif kind == "restrict":
                    removed.extend(np.ravel(np.asarray(a(ctx, env), dtype=float)).tolist())
                else:
                    mask = [_truth(a(ctx, {**env, "angle": x}), b, decl) for x in actions]
                    keep = actions[np.asarray(mask, dtype=bool)]
                    return keep[~np.isin(keep, removed)]
            return None
        return run

    # ----------------------------------------------------------------------------- effects
    def _effect(self, decl: Declaration):
        block = self._effect_block(decl.node.children[1], decl)

        def effect(ctx, env, acc):
            _enter(ctx, decl)
            try:
                block(ctx, env, acc)
            finally:
                ctx.depth -= 1
        return effect

    def _effect_block(self, block: Tree, decl: Declaration):
        statements = []
        for st in block.children:
            kind = st.data
            if kind == "assign":
                statements.append((kind, str(st.children[0]), self._expr(st.children[1], decl), st))
            elif kind == "if_stmt":
                statements.append((kind, self._branch(st, decl, self._effect_block), None, st))
            elif kind in ("reward", "cost"):
                statements.append((kind, self._expr(st.children[0], decl), None, st))
            elif kind == "prediction":
                target = "S" if len(st.children) == 1 else str(st.children[0])
                statements.append((kind, target, self._expr(st.children[-1], decl), st))
            elif kind == "terminate":
                statements.append((kind, str(st.children[0]), len(st.children) > 1, st))

        def run(ctx, env, acc):
            for kind, a, b, st in statements:
                if kind == "assign":
                    env[a] = b(ctx, env)
                elif kind == "if_stmt":
                    chosen = a(ctx, env)
                    if chosen is not None:
                        chosen(ctx, env, acc)
                elif kind == "reward":
                    acc["reward"] += _number(a(ctx, env), st, decl)
                elif kind == "cost":
                    acc["cost"] = _number(a(ctx, {**env, "cost": acc["cost"]}), st, decl)
                elif kind == "prediction":
                    acc["predictions"][a] = b(ctx, env)
                else:
                    acc["terminate"].append(a)
                    acc["reset"] = acc["reset"] or b
        return run


def compile_program(program: Program) -> CompiledProgram:
    """Compile a grounded program once (see :class:`CompiledProgram`)."""
    return CompiledProgram(program)


# ---------------------------------------------------------------------- shared semantics (as the runtime's)
def _root(program: Program) -> Declaration:
    return Declaration("program", "<program>", Tree("program", []), program.files[0] if program.files else "<string>",
                       ())


def _checked(program: Program, state) -> Mapping[str, Any]:
    if not isinstance(state, Mapping):
        raise ProgramError(f"the state must map names to values, got a {type(state).__name__}",
                           program.files[0] if program.files else "<string>")
    return state


def _enter(ctx: _Context, decl: Declaration) -> None:
    if ctx.depth > 50:
        raise decl.error("declarations nest more than 50 deep", decl.node)
    ctx.depth += 1


def _guard(fn, decl: Declaration):
    try:
        return fn()
    except ProgramError:
        raise
    except (ValueError, TypeError, IndexError, ZeroDivisionError, OverflowError, KeyError) as e:
        raise decl.error(f"cannot evaluate: {e}", decl.node) from None

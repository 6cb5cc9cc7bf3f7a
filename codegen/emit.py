"""C99 emission of an :class:`EquationsOfMotion`: one CSE per function, stamped files.

Each generated function gets the intermediate definitions its outputs need and
one common-subexpression elimination over all of its outputs together; the
result is ordered so every temporary is defined before use. The output is
deterministic: the same equations give the same bytes in any process.
"""

from __future__ import annotations

import heapq
import json
import re
import string
from collections import Counter
from dataclasses import dataclass, field
from importlib import resources

import symengine as se
import sympy as sp

from .printer import CPrinter, cholesky_ops, count_ops, solve_ops, to_symengine, total

INDENT = "    "


@dataclass
class Function:
    """One C function: a name, its C parameter list and its ``(target, expr)`` outputs."""

    name: str
    params: str
    outputs: list
    doc: str


@dataclass
class EmittedFunction:
    """A function's C: its ``body`` and, when it is long, the ``parts`` it calls.

    A long function is cut into parts of about :data:`PART_OPS` operations,
    each a C function of its own; the values one part leaves for a later one
    live in a work vector ``w`` of ``nwork`` doubles, allocated on the stack of
    the function (a slot is reused once its last reader has run). Register
    allocation, which is what compilers spend their time on in long
    straight-line code, then works on one part at a time, and the parts are
    compiled in parallel in translation units of their own. A single
    expression larger than :data:`STATEMENT_NODES` nodes (the long sums of shape
    integrals of a flexible link) is first cut into partial sums.
    """

    name: str
    body: str
    ops: Counter
    parts: list = field(default_factory=list)  # (operations, C text of one part function)
    nwork: int = 0


#: Operations of one part function before the next begins (measured in benchmarks/build_levers.py).
PART_OPS = 2000
#: Largest expression (in nodes of its tree) in one statement: bigger sums are cut into partial sums.
STATEMENT_NODES = 2000
#: Operations of the parts in one translation unit (the files compiled in parallel).
UNIT_OPS = 10000


def _ordered(assign: dict, order: dict, outputs):
    """Statements in dependency order: each output right after the assignments it needs
    (stable, hash-free). Items are ``(symbol, None)`` for an assignment, ``(None, k)``
    for output ``k``."""
    done, out = set(), []
    for k, (_, expr) in enumerate(outputs):
        roots = sorted((s for s in expr.free_symbols if s in assign), key=order.__getitem__)
        stack = [(r, False) for r in reversed(roots)]
        while stack:
            sym, expanded = stack.pop()
            if sym in done:
                continue
            if expanded:
                done.add(sym)
                out.append((sym, None))
                continue
            stack.append((sym, True))
            deps = sorted((s for s in assign[sym].free_symbols if s in assign and s not in done),
                          key=order.__getitem__)
            stack.extend((d, False) for d in reversed(deps))
        out.append((None, k))
    return out


class _Splitter:
    """Cuts sums of more than ``limit`` expression nodes into named partial sums (added to ``assign``)."""

    def __init__(self, assign: dict, order: dict, limit: int):
        self.assign, self.order, self.limit = assign, order, limit
        self.size: dict = {}
        self.count = 0

    def nodes(self, e) -> int:
        n = self.size.get(e)
        if n is None:
            n = self.size[e] = 1 + sum(self.nodes(a) for a in e.args)
        return n

    def name(self, e):
        sym = se.Symbol(f"_sum{self.count}")
        self.count += 1
        self.assign[sym] = e
        self.order[sym] = len(self.order)
        return sym

    def split(self, e):
        if self.nodes(e) <= self.limit:
            return e
        args = [self.split(a) for a in e.args]
        if not isinstance(e, se.Add):
            return e.func(*args)
        groups, load = [[]], 0
        for a in args:
            w = self.nodes(a)
            if groups[-1] and load + w > self.limit:
                groups.append([])
                load = 0
            groups[-1].append(a)
            load += w
        if len(groups) == 1:
            return e.func(*args)
        return se.Add(*[self.name(se.Add(*g)) if len(g) > 1 else g[0] for g in groups])


def _arg_names(params: str) -> list[str]:
    return [a.strip().split()[-1].lstrip("*") for a in params.split(",")]


def emit_function(eom, fn: Function, names: dict, part_ops: int | None = None) -> EmittedFunction:
    """CSE (symengine) over ``fn``'s outputs and the intermediates they need, ordered, printed.

    ``names`` maps input symbol names to their C spelling (:func:`input_names`);
    ``part_ops`` overrides :data:`PART_OPS` (for measurements; 0: never cut).
    """
    exprs = [sp.sympify(e) for _, e in fn.outputs]
    defs = [(se.Symbol(sym.name), eom.symengine_def(sym)) for sym, _ in eom.needed_defs(exprs)]
    return emit_converted(fn, defs, [to_symengine(e) for e in exprs], names, part_ops)


def emit_converted(fn: Function, defs: list, exprs: list, names: dict, part_ops: int | None = None) -> EmittedFunction:
    """:func:`emit_function` of outputs ``exprs`` (symengine, over ``fn.outputs``' targets) that use
    the ordered intermediates ``defs`` (``(symengine symbol, expression)``)."""
    limit = PART_OPS if part_ops is None else part_ops
    converted = [e for _, e in defs] + list(exprs)
    reps, reduced = se.cse(converted)
    assign = dict(reps)
    assign.update((sym, e) for (sym, _), e in zip(defs, reduced[: len(defs)]))
    outputs = [(target, e) for (target, _), e in zip(fn.outputs, reduced[len(defs):])]
    order = {s: k for k, s in enumerate(assign)}
    if limit:
        splitter = _Splitter(assign, order, STATEMENT_NODES)
        for sym in list(assign):
            assign[sym] = splitter.split(assign[sym])
        outputs = [(target, splitter.split(e)) for target, e in outputs]
    statements = _ordered(assign, order, outputs)
    counts = [count_ops(assign[sym] if sym is not None else outputs[out][1]) for sym, out in statements]
    ops = sum(counts, Counter())
    cost = [total(c) + 1 for c in counts]

    # names: the intermediates keep theirs, CSE temporaries and partial sums are numbered in order of use
    taken = set(names.values()) | {s.name for s, _ in defs}
    if "w" in taken:
        raise RuntimeError(f"{fn.name}: an intermediate is named 'w', the name of the work vector")
    numbered = {s for s, _ in reps} | {s for s in assign if s.name.startswith("_sum")}
    local, k = {}, 0
    for sym, _ in statements:
        if sym is not None:
            if sym in numbered:
                while f"c{k}" in taken:
                    k += 1
                local[sym] = f"c{k}"
                k += 1
            else:
                local[sym] = sym.name

    # parts: consecutive statements of about ``limit`` operations each
    chunk, load, c = [], 0, 0
    for w in cost:
        if limit and load and load + w > limit:
            c += 1
            load = 0
        chunk.append(c)
        load += w
    nparts = c + 1
    chunk_of = {sym: chunk[i] for i, (sym, _) in enumerate(statements) if sym is not None}
    # values used in a later part than their own live in the work vector; a slot is free again
    # in the parts after its last reader
    spelled, nwork = dict(names), 0
    if nparts > 1:
        last = {}
        for i, (sym, out) in enumerate(statements):
            expr = assign[sym] if sym is not None else outputs[out][1]
            for s in expr.free_symbols:
                if s in chunk_of and chunk_of[s] != chunk[i]:
                    last[s] = max(last.get(s, chunk[i]), chunk[i])
        free, release, slot = [], {}, {}
        for i, (sym, _) in enumerate(statements):
            for s in release.pop(chunk[i], []):
                heapq.heappush(free, slot[s])
            if sym in last:
                slot[sym] = heapq.heappop(free) if free else nwork
                nwork = max(nwork, slot[sym] + 1)
                release.setdefault(last[sym] + 1, []).append(sym)
        for s in slot:
            spelled[s.name] = f"w[{slot[s]}]"
    spelled.update((s.name, local[s]) for s in local if s.name not in spelled)
    printer = CPrinter(spelled)

    lines = []
    for sym, out in statements:
        if sym is None:
            target, e = outputs[out]
            lines.append(f"{INDENT}{target} = {printer.doprint(e)};")
        elif spelled[sym.name].startswith("w["):
            lines.append(f"{INDENT}{spelled[sym.name]} = {printer.doprint(assign[sym])};")
        else:
            lines.append(f"{INDENT}const double {local[sym]} = {printer.doprint(assign[sym])};")
    if nparts == 1:
        return EmittedFunction(fn.name, "\n".join(lines), ops)
    weights = [0] * nparts
    for c, w in zip(chunk, cost):
        weights[c] += w
    args = _arg_names(fn.params)
    voids = " ".join(f"(void){a};" for a in args)
    parts, calls = [], [f"{INDENT}double w[{max(nwork, 1)}];"]  # ISO C has no arrays of size 0
    for c in range(nparts):
        body = [line for line, ch in zip(lines, chunk) if ch == c]
        pname = f"{fn.name}_part{c}"
        parts.append((weights[c], f"APPELL_PART void {pname}({fn.params}, double *APPELL_RESTRICT w)\n{{\n"
                                  f"{INDENT}{voids}\n" + "\n".join(body) + "\n}\n"))
        calls.append(f"{INDENT}{pname}({', '.join(args)}, w);")
    return EmittedFunction(fn.name, "\n".join(calls), ops, parts, nwork)


def input_names(eom) -> dict:
    """C spellings of the input symbols: array elements of the C interface."""
    s, names = eom.symbols, {}
    nq = len(s.q)
    for k, sym in enumerate(s.q):
        names[sym] = f"x[{k}]"
    for k, sym in enumerate(s.qd):
        names[sym] = f"x[{nq + k}]"
    for k, sym in enumerate(s.qdd):
        names[sym] = f"qdd[{k}]"
    for k, sym in enumerate(s.pr):
        names[sym] = f"pr[{k}]"
    for k, sym in enumerate(s.u):
        names[sym] = f"u[{k}]"
    for k, sym in enumerate(s.params):
        names[sym] = f"p[{k}]"
    names[s.t] = "t"
    return {sym.name: text for sym, text in names.items()}


def functions(eom, prefix: str, count_parts: bool = False) -> list[Function]:
    """The emitted functions; with ``count_parts``, instead the mass matrix and the forcing
    apart (emitted in C through ``rhs_terms``), whose op counts a benchmark may want."""
    nq, npr = len(eom.symbols.q), len(eom.symbols.pq)
    if eom.mass_matrix is None:  # the O(N) formulation: rhs_direct, and M and f from the inverse dynamics
        if count_parts:
            return []
        M = [[None] * nq for _ in range(nq)]
        forcing = [None] * nq
    else:
        M, forcing = eom.mass_matrix, eom.forcing
    full = [(f"mass[{i * nq + j}]", M[i][j]) for i in range(nq) for j in range(nq)]
    lower = [(f"work[{i * nq + j}]", M[i][j]) for i in range(nq) for j in range(i + 1)]
    force = [(f"f[{i}]", e) for i, e in enumerate(forcing)]
    rhs_force = [(f"xdot[{nq + i}]", e) for i, e in enumerate(forcing)]
    common = "double t, const double *x, const double *pr, const double *p"
    parts = [
        Function(f"{prefix}_mass_matrix", f"{common}, double *mass", full, "mass matrix M, nq x nq row-major"),
        Function(f"{prefix}_forcing", f"{common}, const double *u, double *f", force, "forcing f of M qdd = f"),
    ]
    if count_parts:
        return parts
    if eom.accelerations is None:
        rhs = Function(f"{prefix}_rhs_terms", f"{common}, const double *u, double *work, double *xdot",
                       lower + rhs_force, "lower triangle of M into work and f into xdot[nq:]")
    else:
        rhs = Function(f"{prefix}_rhs_direct", f"{common}, const double *u, double *xdot, double *pivot",
                       [(f"xdot[{nq + i}]", e) for i, e in enumerate(eom.accelerations)]
                       + [(f"pivot[{i}]", e) for i, e in enumerate(eom.pivots)],
                       "q_ddot into xdot[nq:] by the O(N) recursion, and its pivots")
    return [
        rhs,
        Function(
            f"{prefix}_inverse_dynamics",
            "double t, const double *x, const double *qdd, const double *pr, const double *p, double *tau",
            [(f"tau[{i}]", e) for i, e in enumerate(eom.inverse_dynamics)],
            f"generalised forces realising qdd: {nq} free then {npr} prescribed coordinates",
        ),
        Function(f"{prefix}_energy", f"{common}, double *energy",
                 [("energy[0]", eom.kinetic_energy), ("energy[1]", eom.potential_energy)], "kinetic, potential energy"),
        Function(f"{prefix}_points", f"{common}, double *points",
                 [(f"points[{k}]", e) for k, e in enumerate(eom.points)], "base-frame positions, 3 per point, then local tip deflections"),
        Function(
            f"{prefix}_reactions",
            "double t, const double *x, const double *qdd, const double *pr, const double *p, double *wrench",
            [(f"wrench[{i}]", e) for i, e in enumerate(eom.reactions or [sp.nan] * (6 * len(eom.layout.links)))],
            "per link: force and moment the parent exerts at the collar (collar frame), for qdd",
        ),
        Function(f"{prefix}_joint_forces", f"{common}, double *forces",
                 [(f"forces[{k}]", e) for k, (_, e) in enumerate(eom.joint_forces)],
                 "transmission and friction forces of the joint models"),
        Function(f"{prefix}_frames", f"{common}, double *frames",
                 [(f"frames[{k}]", e) for k, e in enumerate(eom.frames)],
                 "per link: collar origin and collar rotation (rows), base frame"),
    ]

# rhs by M and f: rhs_terms is emitted (one CSE over the lower triangle of M and f), rhs solves by Cholesky
_RHS_TERMS_EMITTED = """/* The lower triangle of M into work and f into xdot[nq:], one CSE over both: the hot path of rhs. */
static void ${prefix}_rhs_terms(double t, const double *x, const double *pr, const double *p, const double *u,
                                double *work, double *xdot)
{
    (void)t; (void)x; (void)pr; (void)p; (void)u; (void)work; (void)xdot;
${body_rhs_terms}
}

"""

_RHS_CHOLESKY = """int ${prefix}_rhs(double t, const double *x, const double *pr, const double *p, const double *u, double *xdot)
{
    double work[${PREFIX}_NQ > 0 ? ${PREFIX}_NQ * ${PREFIX}_NQ : 1];
    for (int i = 0; i < ${PREFIX}_NQ; ++i) xdot[i] = x[${PREFIX}_NQ + i];
    ${prefix}_rhs_terms(t, x, pr, p, u, work, xdot);
    int rc = ${prefix}_cholesky(${PREFIX}_NQ, work);
    if (!rc) ${prefix}_cholesky_apply(${PREFIX}_NQ, work, xdot + ${PREFIX}_NQ);
    return rc;
}
"""

# rhs by the O(N) recursion (EquationsOfMotion.accelerations): rhs_direct is emitted; M and f, which
# mass_matrix, forcing and the Jacobian need, come from the inverse dynamics (M e_j = tau(e_j) - tau(0))
_RHS_TERMS_FROM_ID = """/* The lower triangle of M into work and f into xdot[nq:] from the inverse dynamics (the O(N)
 * formulation emits no mass-matrix expressions): M e_j = tau(e_j) - tau(0), f = u - tau(0). */
static void ${prefix}_rhs_terms(double t, const double *x, const double *pr, const double *p, const double *u,
                                double *work, double *xdot)
{
    enum { NQ = ${PREFIX}_NQ, NE = ${PREFIX}_NEFFORT };
    double qdd[NQ > 0 ? NQ : 1] = {0.0}, tau0[NE > 0 ? NE : 1], tau[NE > 0 ? NE : 1];
    ${prefix}_inverse_dynamics(t, x, qdd, pr, p, tau0);
    for (int i = 0; i < NQ; ++i) xdot[NQ + i] = u[i] - tau0[i];
    for (int j = 0; j < NQ; ++j) {
        qdd[j] = 1.0;
        ${prefix}_inverse_dynamics(t, x, qdd, pr, p, tau);
        qdd[j] = 0.0;
        for (int i = j; i < NQ; ++i) work[i * NQ + j] = tau[i] - tau0[i];
    }
}

"""

_RHS_DIRECT = """/* q_ddot into xdot[nq:] by the O(N) articulated recursion, and the pivots of its condensations (one per
 * free coordinate, all positive iff M is positive definite). */
static void ${prefix}_rhs_direct(double t, const double *x, const double *pr, const double *p, const double *u,
                                 double *xdot, double *pivot)
{
    (void)t; (void)x; (void)pr; (void)p; (void)u; (void)xdot; (void)pivot;
${body_rhs_direct}
}

int ${prefix}_rhs(double t, const double *x, const double *pr, const double *p, const double *u, double *xdot)
{
    double pivot[${PREFIX}_NQ > 0 ? ${PREFIX}_NQ : 1];
    for (int i = 0; i < ${PREFIX}_NQ; ++i) xdot[i] = x[${PREFIX}_NQ + i];
    ${prefix}_rhs_direct(t, x, pr, p, u, xdot, pivot);
    for (int i = 0; i < ${PREFIX}_NQ; ++i)
        if (!(pivot[i] > 0.0)) return i + 1;
    return 0;
}
"""


def _template(name: str) -> string.Template:
    return string.Template(resources.files("appell.codegen").joinpath("templates", name).read_text())


def codegen_fingerprint() -> str:
    """Hash of the generator's own source, so a changed generator never reuses old code."""
    from appell.models import codegen_fingerprint as fp

    return fp()


_PART_MACROS = """#if defined(__GNUC__)
#define APPELL_PART __attribute__((visibility("hidden")))
#else
#define APPELL_PART
#endif
#define APPELL_RESTRICT restrict"""


_JACOBIAN_FUNCTIONS = """
/* d tau / d [q, q_dot] of the free coordinates' inverse dynamics at fixed qdd (nq x 2 nq, row-major):
 * the chain rule through the recursion, emitted by appell.codegen.derivatives. */
void ${prefix}_id_jacobian(double t, const double *x, const double *qdd, const double *pr, const double *p,
                           double *jac)
{
    (void)t; (void)x; (void)qdd; (void)pr; (void)p; (void)jac;
${body}
}

/* d xdot / d x of rhs (2 nq x 2 nq, row-major) when the inputs change with the state as dudx (nq x 2 nq,
 * row-major; NULL: fixed inputs): M qdd = f with f = u - tau(qdd = 0) gives
 * d qdd / dx = M^-1 (du/dx - d tau/dx at the current qdd). minv (nq x nq; NULL: not wanted) receives M^-1,
 * the derivative of qdd with respect to u. Returns 0, or k > 0 if M is not positive definite at pivot k. */
int ${prefix}_jacobian(double t, const double *x, const double *pr, const double *p, const double *u,
                       const double *dudx, double *jac, double *minv)
{
    enum { NQ = ${PREFIX}_NQ, NX = 2 * ${PREFIX}_NQ };
    double work[NQ > 0 ? NQ * NQ : 1], xdot[NQ > 0 ? NX : 1];
    double *lower = jac + NQ * NX; /* the rows of d qdd / dx, solved in place, all columns at once */
    ${prefix}_rhs_terms(t, x, pr, p, u, work, xdot);
    int rc = ${prefix}_cholesky(NQ, work);
    if (rc) return rc;
    ${prefix}_cholesky_apply(NQ, work, xdot + NQ);
    ${prefix}_id_jacobian(t, x, xdot + NQ, pr, p, lower);
    for (int i = 0; i < NQ; ++i)
        for (int j = 0; j < NX; ++j) jac[i * NX + j] = (j == NQ + i) ? 1.0 : 0.0;
    for (int k = 0; k < NQ * NX; ++k) lower[k] = (dudx ? dudx[k] : 0.0) - lower[k];
    ${prefix}_cholesky_apply_rows(NQ, NX, work, lower);
    if (minv) {
        for (int i = 0; i < NQ; ++i)
            for (int j = 0; j < NQ; ++j) minv[i * NQ + j] = (i == j) ? 1.0 : 0.0;
        ${prefix}_cholesky_apply_rows(NQ, NQ, work, minv);
    }
    return 0;
}

/* d points / d q ((3 npoints + ndeflections) x nq, row-major): the derivatives of ${prefix}_points. */
void ${prefix}_points_jacobian(double t, const double *x, const double *pr, const double *p, double *jac)
{
    (void)t; (void)x; (void)pr; (void)p; (void)jac;
${points_body}
}
"""

_JACOBIAN_PROTOTYPES = """/* d tau / d [q, q_dot] (nq x 2 nq) of the free coordinates' inverse dynamics at fixed qdd (nq). */
void ${prefix}_id_jacobian(double t, const double *x, const double *qdd, const double *pr, const double *p,
                           double *jac);
/* d xdot / d x (2 nq x 2 nq) of rhs, the inputs changing with the state as dudx (nq x 2 nq, or NULL for
 * fixed inputs); minv (nq x nq, or NULL) receives M^-1 = d qdd / d u. Returns 0, or k > 0 as rhs. */
int ${prefix}_jacobian(double t, const double *x, const double *pr, const double *p, const double *u,
                       const double *dudx, double *jac, double *minv);
/* d points / d q ((3 npoints + ndeflections) x nq) of ${prefix}_points. */
void ${prefix}_points_jacobian(double t, const double *x, const double *pr, const double *p, double *jac);
"""


def jacobian_functions(eom, prefix: str, names: dict, part_ops: int | None = None):
    """``[(Function, EmittedFunction)]`` of ``<prefix>_id_jacobian`` and ``<prefix>_points_jacobian``:
    the forward derivatives (:mod:`appell.codegen.derivatives`) of the free coordinates' inverse
    dynamics along q and q_dot, and of the points along q."""
    from .derivatives import forward_derivatives

    s = eom.symbols
    nq = len(s.q)
    out = []
    for fname, args, outputs, directions, doc in [
        ("id_jacobian", "double t, const double *x, const double *qdd, const double *pr, const double *p, double *jac",
         eom.inverse_dynamics[:nq], list(s.q) + list(s.qd), "d tau / d [q, q_dot] at fixed qdd"),
        ("points_jacobian", "double t, const double *x, const double *pr, const double *p, double *jac",
         eom.points, list(s.q), "d points / d q"),
    ]:
        defs, jac = forward_derivatives(eom, outputs, directions)
        nd = len(directions)
        fn = Function(f"{prefix}_{fname}", args,
                      [(f"jac[{i * nd + j}]", None) for i in range(len(outputs)) for j in range(nd)], doc)
        out.append((fn, emit_converted(fn, defs, [e for row in jac for e in row], names, part_ops)))
    return out


_SENSITIVITY_FUNCTIONS = """
/* The tangents of the free coordinates' inverse dynamics at fixed qdd, ${block} at once: dtau (${block} x nq)
 * along the rows of dx (${block} x 2 nq, over x) and dp (${block} x ${ns}, over the parameters it was built for:
 * ${sens_names}), by the chain rule through the recursion (the values and local partials once for all). */
void ${prefix}_id_tangent(double t, const double *x, const double *qdd, const double *pr, const double *p,
                          const double *dx, const double *dp, double *dtau)
{
    (void)t; (void)x; (void)qdd; (void)pr; (void)p; (void)dx; (void)dp; (void)dtau;
${id_body}
}

/* The same for one tangent (a row of dx and of dp): a last block of at most ${single} tangents costs less
 * through it, one at a time, than padded to ${block}. */
void ${prefix}_id_tangent1(double t, const double *x, const double *qdd, const double *pr, const double *p,
                           const double *dx, const double *dp, double *dtau)
{
    (void)t; (void)x; (void)qdd; (void)pr; (void)p; (void)dx; (void)dp; (void)dtau;
${id1_body}
}

/* The tangent of ${prefix}_points along dx (over x; only q enters) and dp (${ns}). */
void ${prefix}_points_tangent(double t, const double *x, const double *pr, const double *p, const double *dx,
                              const double *dp, double *dpoints)
{
    (void)t; (void)x; (void)pr; (void)p; (void)dx; (void)dp; (void)dpoints;
${points_body}
}

/* xdot of rhs and, for ncol tangents (rows of dx: ncol x 2 nq, dp: ncol x ${ns}, du: ncol x nq or NULL for
 * none), the tangents of xdot in dxdot (ncol x 2 nq): M d qdd = du - d tau(at the current qdd), one Cholesky
 * factor for all of them. A column of d xdot / d p is the tangent along dx = 0, du = 0 and dp a unit vector;
 * the forward sensitivities S' = (d f / d x) S + d f / d p are the tangents along dx = S. Returns 0, or k > 0
 * if M is not positive definite at pivot k. */
int ${prefix}_sensitivity(double t, const double *x, const double *pr, const double *p, const double *u, int ncol,
                          const double *dx, const double *dp, const double *du, double *xdot, double *dxdot)
{
    enum { NQ = ${PREFIX}_NQ, NX = 2 * ${PREFIX}_NQ, NS = ${ns}, B = ${block} };
    double work[NQ > 0 ? NQ * NQ : 1], b[NQ > 0 ? NQ : 1];
    double bx[NX > 0 ? B * NX : 1], bp[NS > 0 ? B * NS : 1], bt[NQ > 0 ? B * NQ : 1];
    for (int i = 0; i < NQ; ++i) xdot[i] = x[NQ + i];
    ${prefix}_rhs_terms(t, x, pr, p, u, work, xdot);
    int rc = ${prefix}_cholesky(NQ, work);
    if (rc) return rc;
    ${prefix}_cholesky_apply(NQ, work, xdot + NQ);
    for (int c0 = 0; c0 < ncol; c0 += B) {
        const int nb = ncol - c0 < B ? ncol - c0 : B;
        if (nb <= ${single}) { /* a last, short block: one tangent at a time */
            for (int j = 0; j < nb; ++j)
                ${prefix}_id_tangent1(t, x, xdot + NQ, pr, p, dx + (long)(c0 + j) * NX, dp + (long)(c0 + j) * NS,
                                      bt + j * NQ);
        } else { /* padded with zero tangents */
            for (int j = 0; j < B; ++j) {
                for (int k = 0; k < NX; ++k) bx[j * NX + k] = j < nb ? dx[(long)(c0 + j) * NX + k] : 0.0;
                for (int k = 0; k < NS; ++k) bp[j * NS + k] = j < nb ? dp[(long)(c0 + j) * NS + k] : 0.0;
            }
            ${prefix}_id_tangent(t, x, xdot + NQ, pr, p, bx, bp, bt);
        }
        for (int j = 0; j < nb; ++j) {
            double *o = dxdot + (long)(c0 + j) * NX;
            for (int i = 0; i < NQ; ++i) {
                o[i] = dx[(long)(c0 + j) * NX + NQ + i];
                b[i] = (du ? du[(long)(c0 + j) * NQ + i] : 0.0) - bt[j * NQ + i];
            }
            ${prefix}_cholesky_apply(NQ, work, b);
            for (int i = 0; i < NQ; ++i) o[NQ + i] = b[i];
        }
    }
    return 0;
}
"""

_SENSITIVITY_PROTOTYPES = """/* Parameter derivatives, for the parameters ${sens_names} (dp: ${ns} values over them). */
void ${prefix}_id_tangent(double t, const double *x, const double *qdd, const double *pr, const double *p,
                          const double *dx, const double *dp, double *dtau);
void ${prefix}_id_tangent1(double t, const double *x, const double *qdd, const double *pr, const double *p,
                           const double *dx, const double *dp, double *dtau);
void ${prefix}_points_tangent(double t, const double *x, const double *pr, const double *p, const double *dx,
                              const double *dp, double *dpoints);
int ${prefix}_sensitivity(double t, const double *x, const double *pr, const double *p, const double *u, int ncol,
                          const double *dx, const double *dp, const double *du, double *xdot, double *dxdot);
"""


#: tangents of the inverse dynamics computed together by one call of ``<prefix>_id_tangent`` (vector
#: mode: the inverse dynamics and the local partials once for all of them)
SENSITIVITY_BLOCK = 4
#: a last block of at most this many tangents goes through ``<prefix>_id_tangent1`` one tangent at a time
#: (the inverse dynamics and its partials once per tangent) instead of the block padded with zeros
SENSITIVITY_SINGLE = 2


def sensitivity_functions(eom, prefix: str, names: dict, parameters, part_ops: int | None = None):
    """``[(Function, EmittedFunction)]`` of ``<prefix>_id_tangent`` and ``<prefix>_points_tangent``: the
    directional derivatives (one forward pass, :func:`~appell.codegen.derivatives.forward_derivatives`
    with tangents) of the free coordinates' inverse dynamics along :data:`SENSITIVITY_BLOCK` tangents
    ``(dx, dp)`` at once and of the points along one ``(dx[:nq], dp)``, ``dp`` over the runtime
    parameters named in ``parameters`` (in that order)."""
    from .derivatives import forward_derivatives

    s = eom.symbols
    nq = len(s.q)
    nx, ns = 2 * nq, len(parameters)
    index = {n: k for k, n in enumerate(eom.param_names)}
    chosen = [s.params[index[n]] for n in parameters]
    out = []
    for fname, args, outputs, directions, block, doc in [
        ("id_tangent", "double t, const double *x, const double *qdd, const double *pr, const double *p, "
         "const double *dx, const double *dp, double *dtau", eom.inverse_dynamics[:nq],
         list(s.q) + list(s.qd) + chosen, SENSITIVITY_BLOCK, "d tau along (dx, dp) at fixed qdd"),
        ("id_tangent1", "double t, const double *x, const double *qdd, const double *pr, const double *p, "
         "const double *dx, const double *dp, double *dtau", eom.inverse_dynamics[:nq],
         list(s.q) + list(s.qd) + chosen, 1, "d tau along one (dx, dp) at fixed qdd"),
        ("points_tangent", "double t, const double *x, const double *pr, const double *p, const double *dx, "
         "const double *dp, double *dpoints", eom.points, list(s.q) + chosen, 1, "d points along (dx, dp)"),
    ]:
        # tangent j of the block: dx[j * nx + k] along x (only q for the points), dp[j * ns + k] along p
        nd = len(directions) - ns
        tangent = [[sp.Symbol(f"_tx{j}_{k}") for k in range(nd)] + [sp.Symbol(f"_tp{j}_{k}") for k in range(ns)]
                   for j in range(block)]
        spelled = dict(names)
        for j, col in enumerate(tangent):
            spelled.update((v.name, f"dx[{j * nx + k}]") for k, v in enumerate(col[:nd]))
            spelled.update((v.name, f"dp[{j * ns + k}]") for k, v in enumerate(col[nd:]))
        defs, jac = forward_derivatives(eom, outputs, directions, prefix="T", tangent=tangent)
        target = "dtau" if fname.startswith("id_tangent") else "dpoints"
        n = len(outputs)
        fn = Function(f"{prefix}_{fname}", args, [(f"{target}[{j * n + i}]", None) for j in range(block)
                                                  for i in range(n)], doc)
        out.append((fn, emit_converted(fn, defs, [jac[i][j] for j in range(block) for i in range(n)], spelled,
                                       part_ops)))
    return out


def _renamed_parts(e: EmittedFunction, old: str, new: str) -> EmittedFunction:
    """``e`` with its part functions named ``<new>_<function>_part<k>`` instead of ``<old>_...``."""
    if not e.parts or old == new:
        return e
    pattern = re.compile(rf"\b{re.escape(old)}_(\w+_part\d+)\b")
    swap = lambda text: pattern.sub(rf"{new}_\1", text)  # noqa: E731
    return EmittedFunction(e.name, swap(e.body), e.ops, [(n, swap(t)) for n, t in e.parts], e.nwork)


def emit(eom, module_name: str, count_parts: bool = False, part_ops: int | None = None,
         jacobian: bool = False, parameters=None, part_prefix: str | None = None) -> tuple[dict, dict]:
    """C source and header of ``eom``, and the translation units of its long functions' parts;
    returns ``(files, info)``.

    ``count_parts`` also counts the operations of the mass matrix and of the forcing
    alone (each with its own CSE; costs extra emission time, changes no file).
    ``part_ops`` overrides :data:`PART_OPS` (for measurements; 0 never cuts a function).
    ``jacobian`` adds the analytic derivatives (``id_jacobian`` and ``jacobian``); ``parameters``
    (runtime parameter names, with ``jacobian``; ``[]`` for none, then along the state only) adds the
    derivatives along them (``id_tangent``, ``points_tangent``, ``sensitivity``). ``part_prefix``
    (default ``module_name``) names the part functions: the plain library's name, so that a
    library with the derivatives has the plain one's part files, text for text (compiled once).
    """
    import appell

    prefix = module_name
    names = input_names(eom)
    fns = functions(eom, prefix)
    emitted = [emit_function(eom, fn, names, part_ops) for fn in fns]
    if jacobian:
        for jfn, jem in jacobian_functions(eom, prefix, names, part_ops):
            fns.append(jfn)
            emitted.append(jem)
    if parameters is not None:
        parameters = list(parameters)
        if not jacobian:
            raise ValueError("parameter derivatives need jacobian=True")
        unknown = [n for n in parameters if n not in eom.param_names]
        if unknown:
            raise ValueError(f"unknown parameters {unknown}")
        for sfn, sem in sensitivity_functions(eom, prefix, names, parameters, part_ops):
            fns.append(sfn)
            emitted.append(sem)
    part_prefix = part_prefix or prefix
    emitted = [_renamed_parts(e, prefix, part_prefix) for e in emitted]
    parts = [emit_function(eom, fn, names, part_ops) for fn in functions(eom, prefix, True)] \
        if count_parts else []
    lay = eom.layout
    nq = lay.nq
    ops = {e.name[len(prefix) + 1 :]: dict(sorted(e.ops.items())) for e in emitted}
    direct = eom.accelerations is not None
    chol = cholesky_ops(nq)
    if direct:  # rhs is rhs_direct alone (rhs_terms, for M, f and the Jacobian, calls inverse_dynamics nq + 1 times)
        ops["rhs"] = dict(ops["rhs_direct"])
    else:
        ops["rhs"] = dict(sorted((Counter(ops["rhs_terms"]) + chol).items()))
    ops["cholesky"] = dict(sorted(chol.items()))
    if jacobian:  # rhs, then 2 nq solves (and nq for M^-1 when asked, not counted)
        solves = Counter({k: 2 * nq * v for k, v in solve_ops(nq).items()})
        factor = Counter(ops["rhs"]) if not direct else \
            Counter({k: (nq + 1) * v for k, v in ops["inverse_dynamics"].items()}) + chol  # rhs_terms from ID
        ops["jacobian"] = dict(sorted((factor + Counter(ops["id_jacobian"]) + solves).items()))
    header_ops = dict(ops)
    ops.update({e.name[len(prefix) + 1 :]: dict(sorted(e.ops.items())) for e in parts})
    op_lines = "\n".join(
        f" *   {name:<18} {total(Counter(o)):>7} ops  ({', '.join(f'{k} {v}' for k, v in o.items())})"
        for name, o in header_ops.items()
    ) + ("\n *   (rhs is the O(N) recursion rhs_direct; rhs_terms, which mass_matrix, forcing and the Jacobian"
         "\n *   call, is nq + 1 inverse dynamics)" if direct else "\n *   (mass_matrix and forcing call rhs_terms)")
    stamp = {
        "generator": f"appell {appell.__version__}",
        "codegen": codegen_fingerprint()[:16],
        "formulation": eom.formulation,
        "spec_hash": lay.topology_hash()[:16],
    }
    units = _units(module_name, emitted, prefix)
    subs = dict(
        prefix=prefix,
        PREFIX=prefix.upper(),
        module=module_name,
        generator=stamp["generator"],
        codegen=stamp["codegen"],
        formulation=eom.formulation,
        spec_hash=stamp["spec_hash"],
        nq=nq,
        npr=lay.npr,
        np=len(eom.param_names),
        npoints=len(lay.point_names),
        ndeflections=len(lay.deflection_names),
        neffort=len(lay.effort_names),
        njoint=len(lay.joint_force_names),
        nlinks=len(lay.links),
        op_lines=op_lines,
        layout_comment=_layout_comment(lay, eom.param_names),
        sources=", ".join([f"{module_name}.c"] + list(units)),
    )
    metadata = {
        "module": module_name,
        "model_id": eom.notes.get("model_id", ""),
        **stamp,
        "param_names": list(eom.param_names),
        "q_names": list(lay.q_names),
        "prescribed_names": list(lay.prescribed_names),
        "point_names": list(lay.point_names),
        "deflection_names": list(lay.deflection_names),
        "joint_force_names": list(lay.joint_force_names),
        "ops": header_ops,
        "units": len(units) + 1,
    }
    if parameters is not None:
        metadata["sensitivity_params"] = parameters
    body = {f"body_{e.name[len(prefix) + 1:]}": e.body for e in emitted}
    jac_bodies = dict(body=body.pop("body_id_jacobian", None), points_body=body.pop("body_points_jacobian", None))
    sens_subs = dict(ns=len(parameters or ()), block=SENSITIVITY_BLOCK, single=SENSITIVITY_SINGLE,
                     sens_names=", ".join(parameters or ()) or "none", id_body=body.pop("body_id_tangent", None),
                     id1_body=body.pop("body_id_tangent1", None),
                     points_body=body.pop("body_points_tangent", None))
    jacobian_text = string.Template(_JACOBIAN_FUNCTIONS).substitute(subs, **jac_bodies) if jacobian else ""
    if parameters is not None:
        jacobian_text += string.Template(_SENSITIVITY_FUNCTIONS).substitute(subs, **sens_subs)
    jacobian_subs = dict(
        jacobian_functions=jacobian_text,
        jacobian_entries=(f"{prefix}_id_jacobian,\n    {prefix}_jacobian,\n    {prefix}_points_jacobian,"
                          if jacobian else "NULL,\n    NULL,\n    NULL,"),
    )
    metadata["jacobian"] = bool(jacobian)
    prototypes = [f"void {part_prefix}{e.name[len(prefix):]}_part{k}({fn.params}, double *APPELL_RESTRICT w);"
                  for e, fn in zip(emitted, fns) for k in range(len(e.parts))]
    prelude = "\n" + _PART_MACROS + "\n\n/* the parts of the long functions, in " + ", ".join(units) + " */\n" \
        + "\n".join(prototypes) + "\n" if prototypes else ""
    prototypes_text = string.Template(_JACOBIAN_PROTOTYPES).substitute(subs) if jacobian else ""
    if parameters is not None:
        prototypes_text += string.Template(_SENSITIVITY_PROTOTYPES).substitute(subs, **sens_subs)
    header = _template("model.h.tmpl").substitute(subs, jacobian_prototypes=prototypes_text)
    rhs_subs = dict(
        rhs_terms_function=string.Template(_RHS_TERMS_FROM_ID if direct else _RHS_TERMS_EMITTED).substitute(subs, **body),
        rhs_function=string.Template(_RHS_DIRECT if direct else _RHS_CHOLESKY).substitute(subs, **body),
    )
    source = _template("model.c.tmpl").substitute(subs, **body, **jacobian_subs, **rhs_subs,
                                                  names_array=_c_strings(eom.param_names),
                                                  metadata=_c_literal(json.dumps(metadata, sort_keys=True)),
                                                  part_prelude=prelude)
    files = {f"{module_name}.c": source, f"{module_name}.h": header, **units}
    return files, {"ops": ops, "stamp": stamp, "units": len(units) + 1}


#: functions whose parts go into derivative units (``<module>_deriv<k>.c``), which
#: :mod:`appell.extensions` compiles at ``-O1`` (:data:`appell.extensions.DERIVATIVE_ARGS`)
DERIVATIVE_FUNCTIONS = ("id_jacobian", "points_jacobian", "id_tangent", "id_tangent1", "points_tangent")


def _units(module_name: str, emitted, prefix: str) -> dict:
    """The part functions grouped, in order, into files of about :data:`UNIT_OPS` operations.

    A file holds the parts of one function only and names nothing of the library but the
    parts, so the files of a function are the same text in every library of the model
    (with or without the derivatives): :mod:`appell.extensions` compiles each text once.
    The parts of :data:`DERIVATIVE_FUNCTIONS` go into ``<module>_deriv<k>.c``, the others
    into ``<module>_part<k>.c``."""
    groups = []
    for e in emitted:
        size = UNIT_OPS
        kind = "deriv" if e.name[len(prefix) + 1:] in DERIVATIVE_FUNCTIONS else "part"
        for n, text in e.parts:
            if size + n > UNIT_OPS:
                groups.append((kind, e.name[len(prefix) + 1:], []))
                size = 0
            groups[-1][2].append(text)
            size += n
    units, count = {}, {"part": 0, "deriv": 0}
    for kind, fname, texts in groups:
        name = f"{module_name}_{kind}{count[kind]}.c"
        count[kind] += 1
        units[name] = (f"/* Parts of the function {fname} of a model generated by appell.\n"
                       " * Do not edit: regenerate with `python -m appell.codegen.regenerate` or `appell build`.\n */\n"
                       "#include <math.h>\n\n" + _PART_MACROS + "\n\n" + "\n".join(texts))
    return units


def _c_literal(text: str, width: int = 100) -> str:
    """``text`` as a C string literal, cut into adjacent literals of about ``width`` characters."""
    esc = text.replace("\\", "\\\\").replace('"', '\\"')
    pieces = []
    while esc:
        cut = min(width, len(esc))
        while cut < len(esc) and esc[cut - 1] == "\\":  # never split an escape
            cut += 1
        pieces.append(esc[:cut])
        esc = esc[cut:]
    return "\n".join(f'    "{p}"' for p in pieces) or '    ""'


def _layout_comment(lay, param_names) -> str:
    rows = [" * x   = [q, q_dot], q = " + (", ".join(lay.q_names) or "(none)")]
    rows.append(" * pr  = [q_p, q_p_dot, q_p_ddot], q_p = " + (", ".join(lay.prescribed_names) or "(none)"))
    rows.append(" * u   = generalised forces on q; tau = " + (", ".join(lay.effort_names) or "(none)"))
    rows.append(" * points = " + (", ".join(lay.point_names)) + " (3 each), then the local deflections "
                + (", ".join(lay.deflection_names) or "(none)"))
    rows.append(" * joint forces = " + (", ".join(lay.joint_force_names) or "(none)"))
    rows.append(" * p:")
    rows += [f" *   p[{k}] {n}" for k, n in enumerate(param_names)]
    return "\n".join(rows)


def _c_strings(names) -> str:
    return ",\n".join(f'    "{n}"' for n in names) or '    ""'



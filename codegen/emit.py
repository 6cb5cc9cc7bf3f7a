"""C99 emission of an :class:`EquationsOfMotion`: one CSE per function, stamped files.

Each generated function gets the intermediate definitions its outputs need and
one common-subexpression elimination over all of its outputs together; the
result is ordered so every temporary is defined before use. The output is
deterministic: the same equations give the same bytes in any process.
"""

from __future__ import annotations

import hashlib
import string
from collections import Counter
from dataclasses import dataclass
from importlib import resources

import sympy as sp

from .printer import CPrinter, cholesky_ops, count_ops, total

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
    name: str
    body: str
    ops: Counter


def _ordered(assign: dict, order: dict, outputs):
    """Assignments needed by ``outputs`` in dependency order (stable, hash-free)."""
    done, out = set(), []
    for _, expr in outputs:
        roots = sorted((s for s in expr.free_symbols if s in assign), key=order.__getitem__)
        stack = [(r, False) for r in reversed(roots)]
        while stack:
            sym, expanded = stack.pop()
            if sym in done:
                continue
            if expanded:
                done.add(sym)
                out.append(sym)
                continue
            stack.append((sym, True))
            deps = sorted((s for s in assign[sym].free_symbols if s in assign and s not in done), key=order.__getitem__)
            stack.extend((d, False) for d in reversed(deps))
    return out


def emit_function(eom, fn: Function, printer: CPrinter) -> EmittedFunction:
    exprs = [sp.sympify(e) for _, e in fn.outputs]
    defs = eom.needed_defs(exprs)
    tmp = sp.numbered_symbols("c", real=True, exclude=set(eom.defs) | set(printer._names))
    reps, reduced = sp.cse([e for _, e in defs] + exprs, symbols=tmp, order="canonical")
    assign = dict(reps)
    assign.update((sym, e) for (sym, _), e in zip(defs, reduced[: len(defs)]))
    order = {s: k for k, s in enumerate(assign)}
    outputs = [(target, e) for (target, _), e in zip(fn.outputs, reduced[len(defs) :])]
    lines, ops = [], Counter()
    for sym in _ordered(assign, order, outputs):
        ops += count_ops(assign[sym])
        lines.append(f"{INDENT}const double {printer._print_Symbol(sym)} = {printer.doprint(assign[sym])};")
    for target, e in outputs:
        ops += count_ops(e)
        lines.append(f"{INDENT}{target} = {printer.doprint(e)};")
    return EmittedFunction(fn.name, "\n".join(lines), ops)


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
    return names


def functions(eom, prefix: str, count_parts: bool = False) -> list[Function]:
    """The emitted functions; with ``count_parts``, instead the mass matrix and the forcing
    apart (emitted in C through ``rhs_terms``), whose op counts a benchmark may want."""
    nq, npr = len(eom.symbols.q), len(eom.symbols.pq)
    M = eom.mass_matrix
    full = [(f"mass[{i * nq + j}]", M[i][j]) for i in range(nq) for j in range(nq)]
    lower = [(f"work[{i * nq + j}]", M[i][j]) for i in range(nq) for j in range(i + 1)]
    force = [(f"f[{i}]", e) for i, e in enumerate(eom.forcing)]
    rhs_force = [(f"xdot[{nq + i}]", e) for i, e in enumerate(eom.forcing)]
    common = "double t, const double *x, const double *pr, const double *p"
    parts = [
        Function(f"{prefix}_mass_matrix", f"{common}, double *mass", full, "mass matrix M, nq x nq row-major"),
        Function(f"{prefix}_forcing", f"{common}, const double *u, double *f", force, "forcing f of M qdd = f"),
    ]
    return parts if count_parts else [
        Function(f"{prefix}_rhs_terms", f"{common}, const double *u, double *work, double *xdot", lower + rhs_force,
                 "lower triangle of M into work and f into xdot[nq:]"),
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
    ]


def _template(name: str) -> string.Template:
    return string.Template(resources.files("appell.codegen").joinpath("templates", name).read_text())


def codegen_fingerprint() -> str:
    """Hash of the generator's own source, so a changed generator never reuses old code."""
    from appell.models import codegen_fingerprint as fp

    return fp()


def emit(eom, module_name: str, count_parts: bool = False) -> tuple[dict, dict]:
    """C source, header and Cython wrapper of ``eom``; returns ``(files, info)``.

    ``count_parts`` also counts the operations of the mass matrix and of the forcing
    alone (each with its own CSE; costs extra emission time, changes no file).
    """
    import appell

    prefix = module_name
    printer = CPrinter(input_names(eom))
    emitted = [emit_function(eom, fn, printer) for fn in functions(eom, prefix)]
    parts = [emit_function(eom, fn, printer) for fn in functions(eom, prefix, True)] if count_parts else []
    lay = eom.layout
    nq = lay.nq
    ops = {e.name[len(prefix) + 1 :]: dict(sorted(e.ops.items())) for e in emitted}
    chol = cholesky_ops(nq)
    ops["rhs"] = dict(sorted((Counter(ops["rhs_terms"]) + chol).items()))
    ops["cholesky"] = dict(sorted(chol.items()))
    header_ops = dict(ops)
    ops.update({e.name[len(prefix) + 1 :]: dict(sorted(e.ops.items())) for e in parts})
    op_lines = "\n".join(
        f" *   {name:<18} {total(Counter(o)):>7} ops  ({', '.join(f'{k} {v}' for k, v in o.items())})"
        for name, o in header_ops.items()
    ) + "\n *   (mass_matrix and forcing call rhs_terms)"
    stamp = {
        "generator": f"appell {appell.__version__}",
        "codegen": codegen_fingerprint()[:16],
        "formulation": eom.formulation,
        "spec_hash": lay.topology_hash()[:16],
    }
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
    )
    body = {f"body_{e.name[len(prefix) + 1:]}": e.body for e in emitted}
    header = _template("model.h.tmpl").substitute(subs)
    source = _template("model.c.tmpl").substitute(subs, **body, names_array=_c_strings(eom.param_names))
    c_hash = hashlib.sha256(source.encode()).hexdigest()
    pyx = _template("model.pyx.tmpl").substitute(
        subs,
        source_hash=c_hash,
        model_id=eom.notes.get("model_id", ""),
        param_names=_py_tuple(eom.param_names),
        q_names=_py_tuple(lay.q_names),
        prescribed_names=_py_tuple(lay.prescribed_names),
        point_names=_py_tuple(lay.point_names),
        deflection_names=_py_tuple(lay.deflection_names),
        joint_force_names=_py_tuple(lay.joint_force_names),
        ops_repr=repr(header_ops),
    )
    files = {f"{module_name}.c": source, f"{module_name}.h": header, f"{module_name}.pyx": pyx}
    return files, {"ops": ops, "stamp": stamp}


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


def _py_tuple(names) -> str:
    return "(" + "".join(f"{n!r}, " for n in names) + ")"

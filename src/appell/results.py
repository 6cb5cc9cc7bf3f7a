"""Simulation results: named access, derived quantities, CSV and plots."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np


def _sidecar(path: Path) -> Path:
    """Where :meth:`Result.to_csv` says which model wrote ``path``."""
    return path.with_name(path.name + ".json")


class Result:
    """States at the output times, with the model that made them.

    ``result["arm.q"]`` is a coordinate over time (free or prescribed),
    ``result["arm.q_dot"]`` its rate; ``result.t``, ``result.x`` (samples x states);
    :meth:`energy`, :meth:`points` and :meth:`efforts` evaluate the model along
    the trajectory.
    """

    def __init__(self, model, t, x, p, stats=None, drive=None, z=None, u=None):
        self.model = model
        self.drive = drive  # the C drive that made it (None for a Python input callable u(t, x))
        self._u = u
        self.z = np.zeros((len(t), 0)) if z is None else np.asarray(z, dtype=float)  # PID integrals
        self.t = np.asarray(t, dtype=float)
        self.x = np.ascontiguousarray(x, dtype=float)
        self.p = np.asarray(p, dtype=float)
        self.stats = stats or {}
        self._cache = {}

    # -- forward sensitivities (simulate(..., sensitivities=[...])) ------------------------------
    def _set_sensitivities(self, columns, S, seeds):
        """Keep the sensitivities of a run: ``columns`` name -> row (or slice of rows for ``"x0"``) of
        ``S`` (samples x ncol x nx), ``seeds`` (ncol x n_built) their directions in the library's
        parameters."""
        self._sens_columns, self._S, self._sens_seeds = dict(columns), np.asarray(S), np.asarray(seeds)

    @property
    def sensitivity_names(self):
        """The names ``simulate(..., sensitivities=...)`` integrated (empty without)."""
        return list(getattr(self, "_sens_columns", {}))

    def _column(self, name):
        from .errors import NameNotFound

        cols = getattr(self, "_sens_columns", None)
        if not cols:
            raise NameNotFound("this result has no sensitivities; run simulate(..., sensitivities=[...])")
        if name not in cols:
            raise NameNotFound(f"sensitivity {name!r} was not integrated; this run has {list(cols)} "
                               "(simulate(..., sensitivities=[...]) names them)")
        return cols[name]

    def sensitivity(self, name):
        """``d x / d name`` along the run: (samples x nx) over ``model.x_names`` for a parameter,
        (samples x nx x nx) for ``"x0"`` (``[k, i, j] = d x_i(t_k) / d x0_j``)."""
        c = self._column(name)
        if isinstance(c, slice):
            return np.ascontiguousarray(np.swapaxes(self._S[:, c, :], 1, 2))
        return self._S[:, c, :].copy()

    def output_sensitivity(self, name, output):
        """``d output / d name`` along the run for ``output`` a state (``"arm.q"``), a point
        (``"arm.tip"``: samples x 3, or one axis ``"arm.tip.z"``) or a tip deflection (``"arm.tip_v"``),
        through the compiled derivatives of the points (their dependence on the state and on the
        parameter itself). For ``"x0"`` a trailing axis runs over ``model.x_names``."""
        from .errors import NameNotFound

        m = self.model
        c = self._column(name)
        rows = list(range(c.start, c.stop)) if isinstance(c, slice) else [c]
        if output in m.x_names:
            out = self._S[:, rows, m.x_names.index(output)]
            return out if isinstance(c, slice) else out[:, 0]
        base, axis = output, None
        if output not in m.point_names and output[-2:] in (".x", ".y", ".z") and output[:-2] in m.point_names:
            base, axis = output[:-2], "xyz".index(output[-1])
        if base in m.point_names:
            k = m.point_names.index(base)
            sel = [3 * k + a for a in ((0, 1, 2) if axis is None else (axis,))]
        elif base in m.deflection_names:
            sel = [3 * len(m.point_names) + m.deflection_names.index(base)]
        else:
            raise NameNotFound(f"output {output!r} is not a state, point ('<link>.tip', '<link>.tip.z') or tip "
                               f"deflection of {m.name!r}; see model.x_names, model.point_names, "
                               "model.deflection_names")
        c_ = m._c
        out = np.empty((len(self.t), len(rows), len(sel)))
        for i, (t, x) in enumerate(zip(self.t, self.x)):
            pr = m.prescribed(t)
            for j, r in enumerate(rows):
                out[i, j] = c_.points_tangent(t, x, pr, self.p, self._S[i, r], self._sens_seeds[r])[sel]
        if axis is not None or base in m.deflection_names:
            out = out[:, :, 0]
            return out if isinstance(c, slice) else out[:, 0]
        out = np.swapaxes(out, 1, 2)  # samples x 3 x columns
        return out if isinstance(c, slice) else out[:, :, 0]

    def __len__(self):
        return len(self.t)

    def __repr__(self):
        return f"<appell.Result {self.model.name}: {len(self.t)} samples, t = {self.t[0]:g}..{self.t[-1]:g} s>"

    @property
    def names(self):
        """Every column :meth:`__getitem__` knows."""
        pr = self.model.prescribed_names
        return self.model.x_names + pr + [n + "_dot" for n in pr]

    def __getitem__(self, name):
        m = self.model
        if name in m.x_names:
            return self.x[:, m.x_names.index(name)]
        base, rate = (name[:-4], 1) if name.endswith("_dot") else (name, 0)
        if base in m.prescribed_names:
            return self.prescribed()[:, rate * len(m.prescribed_names) + m.prescribed_names.index(base)]
        from .errors import NameNotFound

        raise NameNotFound(f"{name!r} is not a result column; known: {', '.join(self.names)}")

    @property
    def q(self):
        return self.x[:, : len(self.model.q_names)]

    @property
    def qd(self):
        return self.x[:, len(self.model.q_names) :]

    def _along(self, key, fn):
        if key not in self._cache:
            self._cache[key] = np.array([fn(t, x) for t, x in zip(self.t, self.x)])
        return self._cache[key]

    def prescribed(self):
        """``[q_p, q_p_dot, q_p_ddot]`` of the prescribed coordinates per sample."""
        return self._along("prescribed", lambda t, x: self.model.prescribed(t))

    def energy(self):
        """``(kinetic, potential)`` arrays (J)."""
        e = self._along("energy", lambda t, x: self.model.energy(t, x, self.p))
        return e[:, 0], e[:, 1]

    def points(self):
        """Dict of point name -> (samples x 3) base-frame positions (m), and deflection name ->
        (samples,) local tip deflections (m) of the flexible sections."""
        flat = self._along("points", lambda t, x: self.model._c.points(t, x, self.model.prescribed(t), self.p))
        names = self.model.point_names
        out = {n: flat[:, 3 * k : 3 * k + 3] for k, n in enumerate(names)}
        out.update((n, flat[:, 3 * len(names) + k]) for k, n in enumerate(self.model.deflection_names))
        return out

    def _state(self, k):
        return np.concatenate([self.x[k], self.z[k]])

    def accelerations(self):
        """The free coordinates' accelerations per sample (samples x nq), as the simulation had them."""
        if "qdd" not in self._cache:
            nq, rows = len(self.model.q_names), []
            for k, (t, x) in enumerate(zip(self.t, self.x)):
                if self.drive is not None:
                    rows.append(self.drive(t, self._state(k))[nq : 2 * nq])
                else:
                    rows.append(self.model.rhs(t, x, self.p, None if self._u is None else self._u(t, x))[nq:])
            self._cache["qdd"] = np.array(rows).reshape(len(self.t), nq)
        return self._cache["qdd"]

    def inputs(self):
        """Actuator efforts per sample over ``model.q_names``: input profiles plus controller output
        (N m or N), as the drive applied them; zero where nothing acts."""
        if "inputs" not in self._cache:
            if self.drive is None:
                rows = [self._u(t, x) for t, x in zip(self.t, self.x)]
            else:
                rows = [self.drive.inputs(t, self._state(k))[1] for k, t in enumerate(self.t)]
            self._cache["inputs"] = np.array(rows, dtype=float)
        return self._cache["inputs"]

    def joint_forces(self):
        """Dict ``model.joint_force_names`` -> per-sample transmission / friction force (N m or N)."""
        m = self.model
        flat = self._along("joint_forces", lambda t, x: m._c.joint_forces(t, x, m.prescribed(t), self.p))
        return {n: flat[:, k] for k, n in enumerate(m.joint_force_names)}

    def reactions(self):
        """Dict link name -> (samples x 6) joint reaction wrench (see :meth:`appell.Model.reactions`)
        along the motion, with the accelerations the simulation had."""
        m = self.model
        if "reactions" not in self._cache:
            rows = [np.concatenate(list(m.reactions(t, x, qdd, self.p).values()))
                    for t, x, qdd in zip(self.t, self.x, self.accelerations())]
            self._cache["reactions"] = np.array(rows)
        flat = self._cache["reactions"]
        return {n: flat[:, 6 * k : 6 * k + 6] for k, n in enumerate(m.layout.links)}

    def efforts(self):
        """Generalised forces over ``model.effort_names`` per sample that realise the motion: on a
        free coordinate the applied input (plus control), on a prescribed one the drive force or
        torque; with the joint models (rotor inertia, transmission, friction) included."""
        m = self.model
        nq = len(m.q_names)
        if "efforts" not in self._cache:
            rows = [m.inverse_dynamics(t, x[:nq], x[nq:], qdd, self.p)
                    for t, x, qdd in zip(self.t, self.x, self.accelerations())]
            self._cache["efforts"] = np.array(rows)
        return self._cache["efforts"]

    def animate(self, path, n=20, exaggerate=1.0, frames=100, fps=20, title=None):
        """The arm over time as ``.gif``, ``.mp4`` or an interactive ``.html`` (see :func:`appell.drawing.animate`)."""
        from .drawing import animate

        return animate(self, path, n, exaggerate, frames, fps, title)

    def to_csv(self, path, points=True):
        """Write time, states, prescribed coordinates, energies, efforts (``<coordinate>.effort``:
        applied input on a free coordinate, drive force or torque on a prescribed one), actuator
        inputs (``<coordinate>.input``), joint forces (``<joint>.transmission``, ``.friction``) and,
        optionally, points (``<point>_x`` ...). Beside it, ``<path>.json`` names the model that made
        the result (its name, topology hash, formulation) and holds the parameters it ran with, so
        :meth:`from_csv` can refuse a result of another model and draw it with its own geometry."""
        path = Path(path)
        _sidecar(path).write_text(json.dumps(self._identity(), indent=1), encoding="utf-8")
        T, V = self.energy()
        cols = {"t": self.t}
        cols.update((n, self[n]) for n in self.names)
        cols["kinetic_energy"], cols["potential_energy"] = T, V
        efforts = self.efforts()
        cols.update((f"{n}.effort", efforts[:, k]) for k, n in enumerate(self.model.effort_names))
        kinds = {c.name: c.kind for c in self.model.layout.coordinates}  # actuated: joints and motors
        cols.update((f"{n}.input", u) for n, u in zip(self.model.q_names, self.inputs().T)
                    if kinds[n] in ("q", "eta", "q_motor", "eta_motor"))
        cols.update(self.joint_forces())
        if points:
            for name, xyz in self.points().items():
                if xyz.ndim == 1:  # a local deflection
                    cols[name] = xyz
                    continue
                for k, axis in enumerate("xyz"):
                    cols[f"{name}_{axis}"] = xyz[:, k]
        with path.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(cols)
            w.writerows(np.column_stack(list(cols.values())).tolist())
        return path

    def _identity(self) -> dict:
        m = self.model
        return {"model": m.name, "topology": m.layout.topology_hash(), "formulation": m.formulation,
                "x_names": list(m.x_names), "params": dict(zip(m.param_names, map(float, self.p)))}

    @classmethod
    def from_csv(cls, model, path, what=None):
        """The result :meth:`to_csv` wrote to ``path``, read back for ``model``: refused (an
        :class:`~appell.AppellError`) unless its ``<path>.json`` names the same model (name and
        topology); the parameters are those it ran with. ``what`` starts the error messages."""
        from .errors import AppellError

        path = Path(path)
        what = what or str(path)
        side = _sidecar(path)
        try:
            ident = json.loads(side.read_text(encoding="utf-8"))
        except OSError:
            raise AppellError(f"{what}: {side.name} is missing beside it, which names the model that wrote the "
                              "result; give a CSV written by `appell simulate` (or Result.to_csv) with its .json")\
                from None
        except ValueError as exc:
            raise AppellError(f"{what}: {side.name} is not readable JSON ({exc})") from None
        mine = cls(model, [0.0], model.x0[None, :], model.params())._identity()
        for key in ("model", "topology", "x_names"):
            if ident.get(key) != mine[key]:
                raise AppellError(f"{what}: a result of model {ident.get('model')!r} (topology "
                                  f"{str(ident.get('topology'))[:10]}), not of {model.name!r} (topology "
                                  f"{mine['topology'][:10]}); give a CSV that `appell simulate` wrote for this spec")
        params = ident.get("params", {})
        if set(params) != set(model.param_names):
            raise AppellError(f"{what}: {side.name} does not list the parameters of {model.name}")
        try:
            with path.open(newline="", encoding="utf-8") as fh:
                rows = list(csv.DictReader(fh))
            t = np.array([float(r["t"]) for r in rows])
            x = np.array([[float(r[n]) for n in model.x_names] for r in rows]).reshape(len(rows), -1)
        except OSError as exc:
            raise AppellError(f"{what}: cannot be read ({exc.strerror})") from None
        except (KeyError, ValueError, TypeError) as exc:
            raise AppellError(f"{what}: a column is missing or not a number ({exc}); give the CSV as "
                              "`appell simulate` wrote it") from None
        return cls(model, t, x, model.params({n: params[n] for n in model.param_names}))

    def plot(self, path=None):
        """Joint coordinates and local tip deflections over time, and the tip paths in 3D;
        saved to ``path`` if given."""
        import matplotlib

        if path is not None:
            matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        m = self.model
        joint = {f"{link.name}.{kind}" for link in m.spec.links for kind in ("q", "eta")}
        coords = [n for n in m.q_names + m.prescribed_names if n in joint]
        points = self.points()
        panels = 3 if m.deflection_names else 2
        fig = plt.figure(figsize=(5.5 * panels, 4.5))
        ax = fig.add_subplot(1, panels, 1)
        for n in coords:
            ax.plot(self.t, self[n], label=n)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("joint coordinate [rad or m]")
        ax.grid(True, alpha=0.3)
        if coords:
            ax.legend(fontsize=8)
        if m.deflection_names:
            axd = fig.add_subplot(1, panels, 2)
            for n in m.deflection_names:
                axd.plot(self.t, points[n] * 1e3, label=n)
            axd.set_xlabel("t [s]")
            axd.set_ylabel("local tip deflection [mm]")
            axd.grid(True, alpha=0.3)
            axd.legend(fontsize=8)
        ax3 = fig.add_subplot(1, panels, panels, projection="3d")
        for name, xyz in points.items():
            if name.endswith(".tip"):
                ax3.plot(xyz[:, 0], xyz[:, 1], xyz[:, 2], label=name)
        ax3.set_xlabel("x [m]")
        ax3.set_ylabel("y [m]")
        ax3.set_zlabel("z [m]")
        ax3.legend(fontsize=8)
        ax3.set_title("tip paths (base frame)")
        fig.suptitle(m.name)
        fig.tight_layout()
        if path is not None:
            fig.savefig(path, dpi=110)
            plt.close(fig)
        return fig

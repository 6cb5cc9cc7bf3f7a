"""The arm as drawn: points along every section of every link (``model.shape``), and animations.

A link's sections are drawn from the compiled collar frames (origin and
rotation, ``<model>_frames``) and the beam theory's own fields: in a section's
frame a material point at ``xi = x / l`` sits at

    r(xi) = (xi l + u_f(xi), sum_j phi_j(xi) a_j, sum_j phi_j(xi) b_j),
    u_f   = -1/(2 l) sum_jk (a_j a_k + b_j b_k) H_jk(xi)      (with stiffening),
            - 1/8 int_0^x (v'^2 + w'^2)^2                   (consistent stiffening; the equations
                                                             carry its moments and its tip value),

the front section along the collar's x axis (``l = front_length + eta``), the
tail behind it (length ``L - l``, the collar frame turned by pi about z): the
same map the derivation integrates (``appell.codegen.flexible``), so the front
end is the model's deformed tip. A rigid link is the segment from its collar
to its tip.

:func:`animate` draws a result over time in 3-D (base frame, arm with its beams
deformed by ``exaggerate``, tip paths): a GIF (Pillow) or MP4 (ffmpeg) with
matplotlib, or a self-contained interactive HTML page with plotly (the ``viz``
extra).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import AppellError
from .shapes import _gauss, link_shapes, section_shapes


def _coordinate(model, name, x, pr):
    """A coordinate's value at the state ``x`` (free) or from ``pr`` (prescribed), else 0."""
    if name in model.q_names:
        return float(x[model.q_names.index(name)])
    if name in model.prescribed_names:
        return float(pr[model.prescribed_names.index(name)])
    return 0.0


def _section(shapes, l, a, b, stiffening, xi):
    """``r(xi)`` (n x 3) of one cantilever section in its own frame."""
    v = sum(shapes("phi", j + 1, 0, xi) * aj for j, aj in enumerate(a)) if len(a) else np.zeros_like(xi)
    w = sum(shapes("phi", j + 1, 0, xi) * bj for j, bj in enumerate(b)) if len(b) else np.zeros_like(xi)
    u = np.zeros_like(xi)
    if stiffening:
        for plane in (a, b):
            for j, cj in enumerate(plane):
                for k, ck in enumerate(plane):
                    u -= cj * ck * shapes.factor(("H", min(j, k) + 1, max(j, k) + 1), xi) / (2 * l)
    if stiffening == "consistent":  # and the fourth-order part, -1/8 int_0^x (v'^2 + w'^2)^2
        x, wts = _gauss()
        nodes = np.outer(xi, x)
        s2 = sum(sum(shapes("phi", j + 1, 1, nodes) * c for j, c in enumerate(plane)) ** 2 / l**2
                 for plane in (a, b) if len(plane))  # v'^2 + w'^2
        u -= l * xi * np.sum(wts * np.asarray(s2) ** 2, axis=1) / 8 if len(a) + len(b) else 0.0
    return np.column_stack([xi * l + u, v, w])


def shape(model, t, x, p=None, n=20, exaggerate=1.0) -> dict:
    """Base-frame points along every section of every link at ``(t, x)``: ``{"<link>.front": (n, 3),
    "<link>.tail": (n, 3) (flexible or rigid tails), ...}`` from collar to tip (or tail end); deflections
    (and foreshortening) scaled by ``exaggerate``."""
    x = np.ascontiguousarray(x, dtype=float)
    pv, pr = model.params(p), model.prescribed(t)
    frames = model._c.frames(float(t), x, pr, pv)
    index = model._param_index
    xi = np.linspace(0.0, 1.0, int(n))
    out = {}
    for k, link in enumerate(model.spec.links):
        o, R = frames[k, :3], frames[k, 3:].reshape(3, 3)
        name = link.name
        eta = _coordinate(model, f"{name}.eta", x, pr) if link.has_prismatic else 0.0
        l = pv[index[f"{name}.front_length"]] + eta
        if link.beam == "rigid":
            out[f"{name}.front"] = o + np.outer(xi * l, R[:, 0])
            continue
        shapes = section_shapes(model.spec, link)
        modes = link.modes
        a = [exaggerate * _coordinate(model, f"{name}.v{j}", x, pr) for j in range(1, modes + 1)]
        b = [exaggerate * _coordinate(model, f"{name}.w{j}", x, pr) for j in range(1, modes + 1)]
        out[f"{name}.front"] = o + _section(shapes, l, a, b, link.stiffening, xi) @ R.T
        if link.tail != "none":
            lt = pv[index[f"{name}.length"]] - l
            ta = [exaggerate * _coordinate(model, f"{name}.tail_v{j}", x, pr) for j in range(1, modes + 1)] \
                if link.tail == "flexible" else []
            tb = [exaggerate * _coordinate(model, f"{name}.tail_w{j}", x, pr) for j in range(1, modes + 1)] \
                if link.tail == "flexible" else []
            local = _section(link_shapes(link), lt, ta, tb, link.stiffening and link.tail == "flexible", xi)
            local[:, :2] *= -1.0  # the tail's frame: the collar's turned by pi about z
            out[f"{name}.tail"] = o + local @ R.T
    return out


def animate(result, path, n=20, exaggerate=1.0, frames=100, fps=20, title=None) -> Path:
    """Draw ``result`` (an :class:`appell.Result`) over time to ``path``: ``.gif``, ``.mp4`` or ``.html``;
    ``frames`` evenly spaced samples of the result; the arm (its beams' deflections times
    ``exaggerate``), the base frame and the paths of the link tips."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4", ".html"):
        raise AppellError(f"{path}: animations are written as .gif, .mp4 or .html")
    if len(result.t) < 2:
        raise AppellError("animate: the result has fewer than two samples")
    model = result.model
    picks = np.unique(np.linspace(0, len(result.t) - 1, int(min(frames, len(result.t)))).round().astype(int))
    drawn = [shape(model, result.t[k], result.x[k], result.p, n, exaggerate) for k in picks]
    tips = {name: result.points()[name] for name in model.point_names if name.endswith(".tip")}
    every = np.concatenate([np.concatenate(list(d.values())) for d in drawn] + list(tips.values()))
    lo, hi = every.min(axis=0), every.max(axis=0)
    centre, half = (lo + hi) / 2, max(float(np.max(hi - lo)) / 2, 1e-3) * 1.1
    title = title or f"{model.name}" + (f" (deflections x{exaggerate:g})" if exaggerate != 1 else "")
    if suffix == ".html":
        return _html(path, result, picks, drawn, tips, centre, half, title)
    return _movie(path, result, picks, drawn, tips, centre, half, title, fps, suffix)


def _movie(path, result, picks, drawn, tips, centre, half, title, fps, suffix):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter

    if suffix == ".mp4" and not FFMpegWriter.isAvailable():
        raise AppellError(f"{path}: MP4 needs ffmpeg on PATH (apt install ffmpeg); write a .gif or .html instead")
    fig = plt.figure(figsize=(6, 5))
    ax = fig.add_subplot(projection="3d")
    lines = {name: ax.plot([], [], [], lw=2.5)[0] for name in drawn[0]}
    paths = {name: ax.plot([], [], [], lw=0.8, ls="--")[0] for name in tips}
    for axis, colour in zip(np.eye(3), ("r", "g", "b")):  # the base frame
        ax.plot(*[[0.0, 0.3 * half * a] for a in axis], color=colour, lw=1)
    ax.set(xlim=(centre[0] - half, centre[0] + half), ylim=(centre[1] - half, centre[1] + half),
           zlim=(centre[2] - half, centre[2] + half), xlabel="x (m)", ylabel="y (m)", zlabel="z (m)")
    label = ax.set_title(title)

    def draw(i):
        for name, line in lines.items():
            pts = drawn[i][name]
            line.set_data_3d(pts[:, 0], pts[:, 1], pts[:, 2])
        for name, line in paths.items():
            seg = tips[name][: picks[i] + 1]
            line.set_data_3d(seg[:, 0], seg[:, 1], seg[:, 2])
        label.set_text(f"{title}  t = {result.t[picks[i]]:.3f} s")
        return list(lines.values()) + list(paths.values())

    movie = FuncAnimation(fig, draw, frames=len(picks), blit=False)
    writer = PillowWriter(fps=fps) if suffix == ".gif" else FFMpegWriter(fps=fps)
    movie.save(str(path), writer=writer)
    plt.close(fig)
    return path


def _html(path, result, picks, drawn, tips, centre, half, title):
    try:
        import plotly.graph_objects as go
    except ImportError:
        raise AppellError('animate: an HTML animation needs plotly: pip install "appell[viz]"') from None

    def traces(i):
        arm = [go.Scatter3d(x=p[:, 0], y=p[:, 1], z=p[:, 2], mode="lines", name=name, line={"width": 6})
               for name, p in drawn[i].items()]
        trail = [go.Scatter3d(x=p[: picks[i] + 1, 0], y=p[: picks[i] + 1, 1], z=p[: picks[i] + 1, 2], mode="lines",
                              name=f"{name} path", line={"width": 2, "dash": "dash"}) for name, p in tips.items()]
        return arm + trail

    frames = [go.Frame(data=traces(i), name=str(i), layout={"title": f"{title}  t = {result.t[k]:.3f} s"})
              for i, k in enumerate(picks)]
    rng = [[c - half, c + half] for c in centre]
    fig = go.Figure(data=traces(0), frames=frames, layout=go.Layout(
        title=title, scene={"xaxis": {"range": rng[0]}, "yaxis": {"range": rng[1]}, "zaxis": {"range": rng[2]},
                            "aspectmode": "cube"},
        updatemenus=[{"type": "buttons", "buttons": [
            {"label": "play", "method": "animate", "args": [None, {"frame": {"duration": 50}, "fromcurrent": True}]},
            {"label": "pause", "method": "animate", "args": [[None], {"mode": "immediate"}]}]}],
        sliders=[{"steps": [{"label": f"{result.t[k]:.2f}", "method": "animate",
                             "args": [[str(i)], {"mode": "immediate"}]} for i, k in enumerate(picks)]}]))
    fig.write_html(str(path), include_plotlyjs=True, full_html=True, auto_play=False)
    return path


__all__ = ["shape", "animate"]

"""Animations of walking: any trajectory of any model, with the slope and the ground.

:func:`animate` builds a :class:`matplotlib.animation.FuncAnimation` from a model
and a :class:`~hybridgait.hybrid.Trajectory`; :func:`save_animation` writes it to
GIF (Pillow, which matplotlib already requires) or MP4 (when ffmpeg is on the
``PATH``); :func:`inline` shows it in Jupyter as an HTML/JavaScript player (no
ffmpeg, no widget extension).

The walker is drawn in the world frame: the slope-frame points of the model are
rotated by the slope ``gamma`` so that walking downhill goes down to the right, and
each step is drawn about its own stance foot, shifted along the slope by the step
lengths already walked.  Frames are taken at uniform times by linear interpolation
within each continuous piece of the trajectory (never across an impact), so
simulate with a small ``max_step`` (the command line uses 1/100 of a step) for smooth
motion.
"""
from __future__ import annotations

import shutil

import matplotlib.pyplot as plt
import numpy as np
from matplotlib import animation as mpl_animation
from matplotlib.patches import Polygon

__all__ = ["animate", "save_animation", "inline", "frame_states", "gif_durations"]

_LEG_COLORS = ("tab:blue", "tab:orange")


def _segments(t):
    cut = np.flatnonzero(np.diff(t) == 0.0) + 1
    edges = np.concatenate([[0], cut, [len(t)]])
    return [(edges[i], edges[i + 1]) for i in range(len(edges) - 1) if edges[i + 1] > edges[i]]


def frame_states(traj, times):
    """States at ``times`` by linear interpolation inside continuous pieces.

    Returns ``(x, segment)``: states ``(len(times), n)`` and the index of the piece
    each time falls in (at an impact time, the piece after the impact).
    """
    segs = _segments(traj.t)
    starts = np.array([traj.t[a] for a, _ in segs])
    out = np.empty((len(times), traj.x.shape[1]))
    which = np.empty(len(times), int)
    for k, tk in enumerate(times):
        j = max(0, int(np.searchsorted(starts, tk, side="right")) - 1)
        a, b = segs[j]
        tt, xx = traj.t[a:b], traj.x[a:b]
        if b - a == 1:
            out[k] = xx[0]
        else:
            out[k] = [np.interp(tk, tt, xx[:, i]) for i in range(xx.shape[1])]
        which[k] = j
    return out, which


def _piece_offsets(model, traj):
    """Along-slope position of the stance foot and leg parity of every continuous piece.

    A new piece starts at every impact; only footfalls (``Impact.footfall``: the
    heel strikes) move the stance foot (by the step length) and swap which physical
    leg is the stance leg.
    """
    segs = _segments(traj.t)
    offsets, parity = np.zeros(len(segs)), np.zeros(len(segs), int)
    shift, par, impacts = 0.0, 0, list(traj.impacts)
    for j in range(1, len(segs)):
        imp = impacts[j - 1] if j - 1 < len(impacts) else None
        if imp is not None and imp.footfall:
            shift += float(model.step_length(imp.state_minus))
            par ^= 1
        offsets[j], parity[j] = shift, par
    return offsets, parity


def _leg_of(link):
    """0 for links of the stance leg, 1 for the swing leg (by the points' names)."""
    return 1 if any("swing" in p or "front" in p for p in link) else 0


def animate(model, traj, *, fps=30, speed=1.0, max_frames=600, follow=None, ax=None,
            title=None, show_time=True, trail=True):
    """Animate ``traj`` of ``model``.

    Parameters
    ----------
    model : walker model
        Must provide ``points(x)`` (slope-frame positions by name), ``links`` (pairs
        of point names) and ``step_length(x_minus)``.
    traj : Trajectory
    fps : int
        Frames per second of the animation.
    speed : float
        Playback speed: 1 is real time in the model's time unit, 0.5 is slow motion.
    max_frames : int
        Upper bound on the number of frames (a long walk is sped up to fit).
    follow : bool, optional
        Move the view with the hip (default: when the walk is longer than about
        three of the walker's heights).
    ax : matplotlib Axes, optional
    title : str, optional
    show_time : bool
        Write the time and the step number in a corner.
    trail : bool
        Trace the hip's path.

    Returns
    -------
    matplotlib.animation.FuncAnimation
        Its figure is ``anim._fig``; save with :func:`save_animation`, show in Jupyter
        with :func:`inline`.
    """
    if not (hasattr(model, "points") and hasattr(model, "links")):
        raise ValueError(f"{type(model).__name__} does not describe its geometry (points, links): "
                         "it cannot be animated")
    if len(traj.t) < 2 or not traj.t[-1] > traj.t[0]:
        raise ValueError("the trajectory must span a positive time to be animated")
    if not (fps > 0 and speed > 0 and max_frames >= 2):
        raise ValueError(f"fps, speed must be > 0 and max_frames >= 2, got {fps}, {speed}, {max_frames}")
    duration = (traj.t[-1] - traj.t[0]) / speed
    n_frames = int(min(max_frames, max(2, round(duration * fps) + 1)))
    times = np.linspace(traj.t[0], traj.t[-1], n_frames)
    states, piece = frame_states(traj, times)
    offsets, parity = _piece_offsets(model, traj)
    gamma = float(getattr(model, "gamma", 0.0))
    c, s = np.cos(gamma), np.sin(gamma)
    rot = np.array([[c, s], [-s, c]])  # slope frame -> world (downhill to the right)

    def world(k):
        pts = model.points(states[k])
        shift = np.array([offsets[piece[k]], 0.0])
        return {name: rot @ (np.asarray(p, float)[:2] + shift) for name, p in pts.items()}

    frames = [world(k) for k in range(n_frames)]
    allpts = np.array([p for f in frames for p in f.values()])
    height = max(1e-9, float(np.ptp(allpts[:, 1])))
    hip_name = "hip" if "hip" in frames[0] else next(iter(frames[0]))
    hips = np.array([f[hip_name] for f in frames])
    span = float(np.ptp(allpts[:, 0]))
    if follow is None:
        follow = span > 3.0 * height
    half = 1.6 * height

    if ax is None:
        fig, ax = plt.subplots(figsize=(7, 4.5) if follow else (max(5.0, min(12.0, 2 + 2.5 * span / height)), 4.5))
    else:
        fig = ax.figure
    # The ground: the slope line through every stance foot, filled below.
    x_lo, x_hi = allpts[:, 0].min() - 2 * height, allpts[:, 0].max() + 2 * height
    d = np.array([c, -s])
    a_, b_ = x_lo / c, x_hi / c
    p0, p1 = d * a_, d * b_
    depth = 0.25 * height
    ax.add_patch(Polygon([p0, p1, p1 - [0, depth], p0 - [0, depth]], closed=True, facecolor="0.85",
                         edgecolor="none", zorder=0))
    ax.plot([p0[0], p1[0]], [p0[1], p1[1]], color="k", lw=1.2, zorder=1)
    if gamma:
        # The horizontal and the label start where the ground is in view at the start:
        # below the walker's leftmost point.
        x_left = float(allpts[:, 0].min())
        g_left = np.array([x_left, -x_left * s / c])
        ax.plot([g_left[0], p1[0]], [g_left[1], g_left[1]], color="0.6", lw=0.6, ls=":", zorder=0)
        ax.annotate(f"slope {np.degrees(gamma):.2f}°", g_left + [0.05 * height, 0.04 * height],
                    fontsize=8, color="0.3")
    lines = []
    for link in model.links:
        line, = ax.plot([], [], "-", lw=3, solid_capstyle="round", zorder=3)
        lines.append((link, line))
    dots, = ax.plot([], [], "o", color="k", ms=3, zorder=4)
    path, = ax.plot([], [], "-", color="0.5", lw=0.6, zorder=2) if trail else (None,)
    label = ax.text(0.02, 0.95, "", transform=ax.transAxes, fontsize=9, va="top") if show_time else None
    ax.set_aspect("equal")
    ax.set_xlabel(f"x ({getattr(model, 'length_unit', 'm')})")
    ax.set_ylabel(f"y ({getattr(model, 'length_unit', 'm')})")
    ax.set_title(title or f"{type(model).__name__}: {traj.steps} step(s), {traj.status}")
    y_lo = min(allpts[:, 1].min(), p1[1]) - depth
    y_hi = allpts[:, 1].max() + 0.15 * height
    if not follow:
        ax.set_xlim(allpts[:, 0].min() - 0.2 * height, allpts[:, 0].max() + 0.2 * height)
        ax.set_ylim(y_lo, y_hi)
    unit = traj.unit_of_time if getattr(traj, "time_unit", None) else getattr(model, "time_unit", "s")
    steps_at = np.array([sum(1 for i in traj.impacts if i.ends_step and i.t <= tk) for tk in times])

    def draw(k):
        f = frames[k]
        for link, line in lines:
            a, b = f[link[0]], f[link[1]]
            line.set_data([a[0], b[0]], [a[1], b[1]])
            line.set_color(_LEG_COLORS[(_leg_of(link) + parity[piece[k]]) % 2])
        dots.set_data([p[0] for p in f.values()], [p[1] for p in f.values()])
        artists = [ln for _, ln in lines] + [dots]
        if path is not None:
            path.set_data(hips[: k + 1, 0], hips[: k + 1, 1])
            artists.append(path)
        if label is not None:
            label.set_text(f"t = {times[k]:.2f} {unit}   step {steps_at[k]}")
            artists.append(label)
        if follow:
            cx = hips[k, 0]
            ax.set_xlim(cx - half * 1.4, cx + half * 1.4)
            ax.set_ylim(hips[k, 1] - 1.15 * height, hips[k, 1] + 0.35 * height)
        return artists

    anim = mpl_animation.FuncAnimation(fig, draw, frames=n_frames, interval=1000.0 / fps,
                                       blit=False, repeat=True)
    anim.hybridgait_fps = fps
    # What save_animation needs to draw the frames itself (_frames_rgb).
    moving = [ln for _, ln in lines] + [dots] + ([path] if path is not None else []) \
        + ([label] if label is not None else [])
    anim.hybridgait_frames = _FrameSpec(fig, draw, n_frames, bool(follow), moving)
    return anim


class _FrameSpec:
    """The figure, frame function, frame count and moving artists of an animation made
    by :func:`animate`."""

    def __init__(self, fig, draw, n_frames, follow, moving):
        self.fig, self.draw, self.n_frames, self.follow = fig, draw, n_frames, follow
        self.moving = sorted(moving, key=lambda a: a.get_zorder())


def _frames_rgb(spec, dpi):
    """RGB frames ``(height, width, 3)`` uint8 of an animation made by :func:`animate`.

    A fixed view draws the still part of the figure once and blits the walker onto
    it for every frame; a view that follows the hip redraws the canvas per frame
    (without ``savefig``'s per-call overhead).  Either way this is the picture
    ``savefig`` makes of each frame, up to the stacking order of the slope's label
    (always under the walker here).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = spec.fig
    old_dpi, old_canvas = fig.dpi, fig.canvas
    canvas = FigureCanvasAgg(fig)  # an Agg canvas whatever the interactive backend
    fig.set_dpi(dpi)
    try:
        if not spec.follow:
            for a in spec.moving:
                a.set_animated(True)
            canvas.draw()
            background = canvas.copy_from_bbox(fig.bbox)
        for k in range(spec.n_frames):
            spec.draw(k)
            if spec.follow:
                canvas.draw()
            else:
                canvas.restore_region(background)
                for a in spec.moving:
                    a.axes.draw_artist(a)
            yield np.asarray(canvas.buffer_rgba())[..., :3].copy()
    finally:
        for a in spec.moving:
            a.set_animated(False)
        fig.set_dpi(old_dpi)
        fig.set_canvas(old_canvas)


def _indexed_frames(spec, dpi):
    """The frames as palette images sharing one palette, so that no encoder quantizes
    every frame on its own.  The palette holds the 256 most frequent colours of the
    first, middle and last frames (a walking figure has a few hundred colours, most
    of them antialiased edges): the flat colours stay exact and an edge pixel takes
    its nearest palette colour."""
    from PIL import Image
    from scipy.spatial import cKDTree

    def packed(a):
        a = a.reshape(-1, 3).astype(np.int32)
        return (a[:, 0] << 16) | (a[:, 1] << 8) | a[:, 2]

    rgb = list(_frames_rgb(spec, dpi))
    colours, counts = np.unique(packed(np.concatenate([rgb[0], rgb[len(rgb) // 2], rgb[-1]])),
                                return_counts=True)
    top = colours[np.argsort(-counts, kind="stable")[:256]]
    table = np.stack([(top >> 16) & 255, (top >> 8) & 255, top & 255], axis=1)
    tree = cKDTree(table)
    flat = table.astype(np.uint8).ravel().tolist()
    # Pillow's own palette mapping looks colours up at 6 bits a channel (white became
    # 252): map exactly where the colour is in the palette, else to the nearest, with
    # a lookup table over all 2^24 colours filled as colours appear.
    lut = np.full(1 << 24, -1, dtype=np.int16)
    out = []
    for f in rgb:
        p = packed(f)
        index = lut[p]
        new = np.unique(p[index < 0])
        if new.size:
            lut[new] = tree.query(np.stack([(new >> 16) & 255, (new >> 8) & 255, new & 255], axis=1))[1]
            index = lut[p]
        im = Image.fromarray(index.astype(np.uint8).reshape(f.shape[:2]), mode="P")
        im.putpalette(flat)
        out.append(im)
    return out


def gif_durations(n, fps):
    """Frame durations (ms) of an ``n``-frame GIF at ``fps``: GIF stores centiseconds,
    so each frame lasts until the next multiple of 10 ms nearest its ideal end, and the
    average rate is ``fps`` (30 fps: 30, 40, 30 ms...; one constant 30 ms would play
    10 % fast)."""
    ends = np.round(np.arange(1, n + 1) * 100.0 / fps) * 10.0
    return np.maximum(np.diff(np.concatenate([[0.0], ends])), 10.0).astype(int).tolist()


def _write_gif(spec, path, fps, dpi):
    indexed = _indexed_frames(spec, dpi)
    indexed[0].save(path, save_all=True, append_images=indexed[1:],
                    duration=gif_durations(len(indexed), fps), loop=0)


_PLAYER = """<div id="{uid}" class="hybridgait-player" style="display:inline-block">
<img id="{uid}-img" alt="frame" src="data:image/png;base64,{first}"/><br/>
<button title="previous frame" onclick="{uid}.step(-1)">&#9646;&#9664;</button>
<button title="play / pause" id="{uid}-btn" onclick="{uid}.toggle()">&#9654;</button>
<button title="next frame" onclick="{uid}.step(1)">&#9654;&#9646;</button>
<input type="range" min="0" max="{last}" value="0" id="{uid}-slider" style="width:55%"
 oninput="{uid}.show(+this.value, true)"/>
<span id="{uid}-label" style="font-family:monospace">1/{n}</span>
<script>
(function() {{
  var frames = [{frames}];
  var k = 0, timer = null, els = null;
  function get() {{  // looked up on first use: the output may not be in the page yet
    if (!els) els = {{img: document.getElementById("{uid}-img"),
                      slider: document.getElementById("{uid}-slider"),
                      label: document.getElementById("{uid}-label"),
                      btn: document.getElementById("{uid}-btn")}};
    return els;
  }}
  function stop() {{ if (timer) {{ clearInterval(timer); timer = null; get().btn.innerHTML = "&#9654;"; }} }}
  function show(i, halt) {{
    if (halt) stop();
    var e = get();
    k = ((i % frames.length) + frames.length) % frames.length;
    e.img.src = "data:image/png;base64," + frames[k];
    e.slider.value = k; e.label.textContent = (k + 1) + "/" + frames.length;
  }}
  window["{uid}"] = {{
    show: show,
    step: function(d) {{ show(k + d, true); }},
    toggle: function() {{
      if (timer) {{ stop(); return; }}
      timer = setInterval(function() {{
        if (!document.body || !document.body.contains(get().img)) {{ stop(); return; }}  // output removed
        show(k + 1);
      }}, {interval});
      get().btn.innerHTML = "&#10074;&#10074;";
    }}
  }};
}})();
</script>
</div>"""


def _player_html(spec, fps, dpi):
    """A self-contained HTML/JavaScript player of the frames (palette PNGs): play and
    pause, frame steps and a slider."""
    import base64
    import io

    encoded = []
    for im in _indexed_frames(spec, dpi):
        buf = io.BytesIO()
        im.save(buf, format="png")
        encoded.append(base64.b64encode(buf.getvalue()).decode("ascii"))
    return _PLAYER.format(uid=_UID, first=encoded[0], last=len(encoded) - 1, n=len(encoded),
                          frames=",".join(f'"{e}"' for e in encoded),
                          interval=max(1, int(round(1000 / fps))))


def ffmpeg_available() -> bool:
    """True if matplotlib can write MP4 (ffmpeg on the ``PATH``)."""
    return shutil.which("ffmpeg") is not None and mpl_animation.writers.is_available("ffmpeg")


def save_animation(anim, path, *, fps=None, dpi=80, close=False):
    """Write ``anim`` to ``path``: ``.gif`` (Pillow) or ``.mp4`` (ffmpeg).

    Returns the path.  With ``close`` the animation's figure is closed afterwards (a
    script or notebook that only wanted the file then shows no stray frame).  Raises
    ``ValueError`` for another extension or an MP4 without ffmpeg (install ffmpeg, or
    write a GIF).
    """
    from pathlib import Path

    path = Path(path)
    fps = fps or getattr(anim, "hybridgait_fps", 30)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"animation path must end in .gif or .mp4, got {str(path)!r}")
    if suffix == ".mp4" and not ffmpeg_available():
        raise ValueError("writing MP4 needs ffmpeg on the PATH; install it or write a .gif")
    spec = getattr(anim, "hybridgait_frames", None)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        if suffix == ".gif" and spec is not None:
            _write_gif(spec, path, fps, dpi)
        else:
            writer = (mpl_animation.PillowWriter(fps=fps) if suffix == ".gif"
                      else mpl_animation.FFMpegWriter(fps=fps))
            anim.save(str(path), writer=writer, dpi=dpi)
    finally:
        if close:
            plt.close(anim._fig)
    return path


#: Stands for the player's element ids in its HTML until it is displayed.
_UID = "hgplayer-uid"


class _Inline:
    """HTML/JavaScript player of an animation, shown by Jupyter through ``_repr_html_``.

    The library's player gets fresh element ids on every display (``_UID`` replaced),
    so the same object shown twice gives two independent players."""

    def __init__(self, html):
        self.html = html

    def _repr_html_(self):
        if _UID not in self.html:
            return self.html
        import uuid

        return self.html.replace(_UID, "hgplayer" + uuid.uuid4().hex[:12])

    def __repr__(self):
        return f"<inline animation, {len(self.html)} characters of HTML>"


def inline(anim, *, close=True, dpi=None):
    """An object that Jupyter displays as an interactive player: play and pause,
    frame steps and a slider, in HTML/JavaScript (no ffmpeg, no widget extension).

    An animation made by :func:`animate` gets the library's player, whose frames are
    drawn as :func:`save_animation` draws them and stored as palette PNGs (for 4
    steps of the kneed walker, 5.5 MB in 3.5 s against 11.8 MB in 20 s for
    ``anim.to_jshtml()``, ``benchmarks/animation.py``); any other animation gets
    ``anim.to_jshtml()``.
    ``dpi`` defaults to the figure's.  With ``close`` the animation's figure is
    closed so the notebook does not also show its last frame as a static picture.
    """
    spec = getattr(anim, "hybridgait_frames", None)
    fps = getattr(anim, "hybridgait_fps", None)
    out = _Inline(_player_html(spec, fps or 30, dpi or spec.fig.dpi) if spec is not None
                  else anim.to_jshtml(fps=fps))
    if close:
        plt.close(anim._fig)
    return out

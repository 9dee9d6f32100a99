"""Notebook friendliness: reprs with names and units, rich HTML reprs, .plot(), animations."""
import matplotlib.pyplot as plt
import numpy as np
import pytest

import hybridgait as hg
from hybridgait.plotting import animate, inline, save_animation
from hybridgait.plotting.animation import frame_states


@pytest.fixture(scope="module")
def walk(compass, compass_cycle):
    return hg.simulate(compass, compass_cycle.state, steps=2, max_step=0.01)


def test_reprs_name_units(compass_cycle, simplest_cycle, walk):
    assert "step_time=0.734346 s" in repr(compass_cycle) and "speed=0.729146 m/s" in repr(compass_cycle)
    assert "sqrt(l/g)" in repr(simplest_cycle)
    assert "] s," in repr(walk) and "th_st" in repr(walk)
    html = compass_cycle._repr_html_()
    assert "<table>" in html and "dth_st" in html and "rad/s" in html and "multiplier 0" in html
    assert "heel_strike" in walk._repr_html_()
    failed = hg.find_limit_cycle(compass_cycle.model, [0.3, -0.3, 5.0, 0.0])
    assert "not found" in failed._repr_html_()


def test_branch_html(simplest, simplest_cycle):
    from hybridgait.analysis import continue_cycles

    b = continue_cycles(simplest, "gamma", start=simplest_cycle, stop=0.0095, detect=False)
    assert "Branch of SimplestWalker in gamma" in b._repr_html_()


def test_diagram_and_basin_html(simplest, compass, compass_cycle):
    from concurrent.futures import ThreadPoolExecutor

    from hybridgait.analysis import BifurcationDiagram, basin_of_attraction, bifurcation_diagram

    d = bifurcation_diagram(simplest, "gamma", [0.009, 0.0095], transient=20, record=4)
    html = d._repr_html_()
    assert "BifurcationDiagram in gamma" in html and "<table>" in html
    assert "period 1" in html and "0.009 .. 0.0095" in html and "step_time" in html
    # A diagram whose walker fell everywhere shows the fall and no step-time range.
    fell = BifurcationDiagram("gamma", np.array([0.2]), (np.array([]),), (np.array([]),),
                              (np.array([]),), np.array([-1]), ("fell",), ("fell forward",))
    html = fell._repr_html_()
    assert "first fall" in html and "step_time" not in html
    with ThreadPoolExecutor(1) as ex:
        b = basin_of_attraction(compass, compass_cycle, n=(3, 3), steps=15, executor=ex)
    html = b._repr_html_()
    assert "Basin of CompassGait on (th_st, dth_st)" in html and "grid points" in html
    assert "rad/s" in html and "%" in html and "gait fraction" in html


def test_plot_methods_delegate(compass_cycle, walk):
    ax = walk.plot(["th_st"])
    assert ax.get_lines()
    ax_p, ax_m = compass_cycle.plot()
    # Three multipliers in the complex plane, the unit circle drawn.
    assert any(len(line.get_xdata()) == 3 for line in ax_m.get_lines())
    plt.close("all")


def test_frames_never_interpolate_across_an_impact(walk):
    t_imp = walk.heel_strikes[0].t
    x, piece = frame_states(walk, np.array([t_imp - 1e-9, t_imp, t_imp + 1e-9]))
    # Just before: the pre-impact state; at and after: the relabelled post-impact state.
    np.testing.assert_allclose(x[0], walk.heel_strikes[0].state_minus, atol=1e-6)
    np.testing.assert_allclose(x[1], walk.heel_strikes[0].state_plus, atol=1e-12)
    assert piece[0] == 0 and piece[1] == piece[2] == 1


@pytest.mark.parametrize("follow", [False, True])
def test_saved_frames_are_the_pictures_savefig_makes(compass, walk, follow):
    # save_animation draws GIF frames itself (blitting the walker onto the still part
    # of a fixed view): every frame must be savefig's picture of it, pixel for pixel,
    # and the figure must come back as it was.
    import io

    from hybridgait.plotting.animation import _frames_rgb

    anim = animate(compass, walk, fps=6, follow=follow)
    spec = anim.hybridgait_frames
    fig = spec.fig
    dpi, canvas = fig.dpi, fig.canvas
    frames = list(_frames_rgb(spec, 60))
    assert len(frames) == spec.n_frames and fig.dpi == dpi and fig.canvas is canvas
    assert not any(a.get_animated() for a in spec.moving)
    for k in (0, spec.n_frames // 2, spec.n_frames - 1):
        spec.draw(k)
        buf = io.BytesIO()
        fig.savefig(buf, format="rgba", dpi=60)
        ref = np.frombuffer(buf.getvalue(), np.uint8).reshape(*frames[k].shape[:2], 4)[..., :3]
        np.testing.assert_array_equal(frames[k], ref)
    assert np.any(frames[0] != frames[-1])  # the walker moved
    plt.close("all")


def test_notebook_player_steps_plays_and_wraps(compass, walk, tmp_path):
    # The player's frames are the saved frames, and its script (run under node with a
    # minimal DOM, where node is installed) steps, wraps around and plays.
    import base64
    import io
    import re
    import shutil
    import subprocess

    from PIL import Image

    from hybridgait.plotting.animation import _frames_rgb

    anim = animate(compass, walk, fps=5)
    n = anim.hybridgait_frames.n_frames
    ref = list(_frames_rgb(anim.hybridgait_frames, 50))
    html = inline(anim, dpi=50)._repr_html_()
    frames = re.findall(r'"([A-Za-z0-9+/=]{100,})"', html)
    assert len(frames) == n
    for k in (0, n - 1):
        with Image.open(io.BytesIO(base64.b64decode(frames[k]))) as im:
            assert im.mode == "P" and im.size == (ref[k].shape[1], ref[k].shape[0])
            err = np.abs(np.asarray(im.convert("RGB"), int) - ref[k]).max(axis=2)
            assert np.mean(err == 0) > 0.99 and np.mean(err) < 0.5  # one shared palette
    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed: the player's script is not run")
    uid = re.search(r'<div id="(hgplayer[0-9a-f]+)"', html).group(1)
    script = re.search(r"<script>(.*)</script>", html, re.S).group(1)
    stub = """var els = {}; var window = {}; var ticks = [];
var document = {getElementById: function(id) { return els[id] || (els[id] = {id: id}); },
                body: {contains: function(e) { return true; }}};
function setInterval(f, ms) { ticks.push(ms); return f; }
function clearInterval(t) {}
"""
    drive = f"""var p = window["{uid}"], lab = document.getElementById("{uid}-label");
p.step(-1); console.log(lab.textContent);
p.step(1); console.log(lab.textContent);
var tick = null; setInterval = function(f, ms) {{ ticks.push(ms); tick = f; return 1; }};
p.toggle(); tick(); tick(); console.log(lab.textContent, ticks[0], document.getElementById("{uid}-btn").innerHTML);
p.toggle(); console.log(document.getElementById("{uid}-btn").innerHTML);
p.show(3, true); console.log(document.getElementById("{uid}-slider").value);
"""
    (tmp_path / "player.js").write_text(stub + script + drive)
    out = subprocess.run([node, str(tmp_path / "player.js")], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0] == f"{n}/{n}" and lines[1] == f"1/{n}"  # wraps backwards and forwards
    assert lines[2] == f"3/{n} 200 &#10074;&#10074;"  # two ticks at 5 fps, pause button shown
    assert lines[3] == "&#9654;" and lines[4] == "3"
    # Each display of the same player gets its own element ids.
    player = inline(animate(compass, walk, fps=5), dpi=30)
    ids = {re.search(r'<div id="(hgplayer[0-9a-f]+)"', player._repr_html_()).group(1) for _ in range(3)}
    assert len(ids) == 3
    plt.close("all")


def test_gif_frame_durations_keep_the_frame_rate():
    from hybridgait.plotting.animation import gif_durations

    d = gif_durations(300, 30)
    assert set(d) == {30, 40} and all(x % 10 == 0 for x in d)
    assert sum(d) == pytest.approx(10_000, abs=10)  # 300 frames at 30 fps: 10 s
    assert gif_durations(5, 25) == [40] * 5 and gif_durations(3, 200) == [10, 10, 10]


def test_animation_to_gif_and_inline_html(compass, walk, tmp_path):
    anim = animate(compass, walk, fps=8)
    path = save_animation(anim, tmp_path / "walk.gif")
    from PIL import Image

    with Image.open(path) as im:
        assert im.n_frames == int(round((walk.t[-1] - walk.t[0]) * 8)) + 1
        total = 0
        for k in range(im.n_frames):
            im.seek(k)
            total += im.info["duration"]
        assert total == pytest.approx(1000 * im.n_frames / 8, abs=10)  # 8 fps on average
    html = inline(animate(compass, walk, fps=4))._repr_html_()
    assert "<script" in html and "hybridgait-player" in html
    with pytest.raises(ValueError, match=".gif or .mp4"):
        save_animation(anim, tmp_path / "walk.avi")
    plt.close("all")
    assert walk.animate(tmp_path / "w2.gif", fps=4, dpi=40).exists()
    assert plt.get_fignums() == []  # the saved animation's figure is closed

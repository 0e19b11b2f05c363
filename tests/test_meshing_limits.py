"""Meshing refuses what would not end: an element estimate before gmsh, Ctrl-C while gmsh meshes."""

import signal
import subprocess
import sys
import time

import pytest

from ductile import meshing
from ductile.errors import MeshError


@pytest.mark.parametrize("make, volume", [
    (lambda h: meshing.box((0.3, 0.2, 0.1), h), 0.3 * 0.2 * 0.1),
    (lambda h: meshing.sphere(0.1, h), 4 / 3 * 3.141592653589793 * 0.1**3),
    (lambda h: meshing.cylinder(0.05, 0.3, h), 3.141592653589793 * 0.05**2 * 0.3),
], ids=["box", "sphere", "cylinder"])
def test_the_estimate_is_an_upper_value_within_a_factor_2_of_gmsh(make, volume):
    """The refusal must not pass a mesh far above the limit nor refuse one far below it: gmsh's
    count must lie in [0.4, 1] times the estimate (measured 0.55-0.90 when it was calibrated)."""
    h = 0.03
    n = make(h).n_elements
    est = meshing.estimate_elements(volume, h)
    assert 0.4 * est <= n <= est, (n, est)


def test_a_mesh_over_the_limit_is_refused_before_gmsh_starts(monkeypatch):
    import gmsh

    def no_gmsh(*a, **k):
        raise AssertionError("gmsh was started")

    monkeypatch.setattr(gmsh, "initialize", no_gmsh)
    with pytest.raises(MeshError, match=r"about 8.49e\+09 tetrahedra .* over the limit of 2e\+06"):
        meshing.box((1.0, 1.0, 1.0), 0.001)
    with meshing.element_limit(100):
        with pytest.raises(MeshError, match="over the limit of 100"):
            meshing.sphere(0.1, 0.03)


def test_element_limit_none_lets_it_mesh():
    with meshing.element_limit(50):
        with pytest.raises(MeshError):
            meshing.box((0.3, 0.2, 0.1), 0.05)
        with meshing.element_limit(None):
            assert meshing.box((0.3, 0.2, 0.1), 0.05).n_elements > 50
    assert meshing._current_limit() == meshing.MAX_ELEMENTS


def test_run_force_lifts_the_limit(tmp_path, monkeypatch):
    from ductile.output.rundir import run_scene

    monkeypatch.setattr(meshing, "MAX_ELEMENTS", 10)
    sc = tmp_path / "s.toml"
    sc.write_text('[mesh]\nbox = { size = [1.0, 0.2, 0.1], h = 0.1 }\n[material]\npreset = "demo_brittle"\n'
                  '[time]\nduration = 0.0005\nframes = 1\n[output]\npictures = false\nvtu = false\n')
    with pytest.raises(MeshError, match="over the limit of 10"):
        run_scene(sc, tmp_path / "a")
    assert not (tmp_path / "a").exists()
    _, summary = run_scene(sc, tmp_path / "b", force=True)
    assert summary["status"] == "ok"


def test_mesh_force_lifts_the_limit_as_run_force_does(tmp_path, monkeypatch, capsys):
    """`ductile mesh` refuses like `ductile run` and takes the same --force. The box's estimate is
    0.006 m^3 / (0.1^3 / (6 sqrt 2)) = 50.9 tetrahedra, over a limit of 10; forced, gmsh writes a
    mesh above the limit (a 0.3 x 0.2 x 0.1 box cut into fewer than 11 tetrahedra would have edges
    of 0.2 m and more, twice h)."""
    from ductile.cli import main
    from ductile.io import read_mesh

    monkeypatch.setattr(meshing, "MAX_ELEMENTS", 10)
    argv = ["mesh", "box", "--size", "0.3", "0.2", "0.1", "--h", "0.1", "-o", str(tmp_path / "b.msh")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "about 50.9 tetrahedra" in err[0] and "over the limit of 10" in err[0], err
    assert "--force" in err[0] and not (tmp_path / "b.msh").exists()
    assert main([*argv, "--force"]) == 0
    assert read_mesh(tmp_path / "b.msh").n_elements > 10
    assert meshing._current_limit() == 10  # lifted for the command only


CHILD = """
import sys
from ductile import meshing
print("meshing", flush=True)
try:
    meshing.box((1.0, 1.0, 1.0), 0.03)  # about 2e5 tetrahedra: a minute or more of gmsh
except KeyboardInterrupt:
    print("interrupted", flush=True)
    sys.exit(130)
print("finished", flush=True)
"""


def test_ctrl_c_stops_meshing_within_seconds():
    p = subprocess.Popen([sys.executable, "-c", CHILD], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert p.stdout is not None and p.stdout.readline().strip() == "meshing"
    time.sleep(3.0)  # gmsh is meshing now
    p.send_signal(signal.SIGINT)
    t0 = time.monotonic()
    out, err = p.communicate(timeout=900)
    elapsed = time.monotonic() - t0
    assert out.strip() == "interrupted" and p.returncode == 130, (out, err)
    assert elapsed < 10, (elapsed, err)  # the whole meshing takes far longer (over 60 s on this machine)


CHILD_EXIT = """
import atexit, sys
from ductile import meshing
atexit.register(lambda: print("finalized", flush=True))
print("meshing", flush=True)
try:
    meshing.box((1.0, 1.0, 1.0), 0.03)
except KeyboardInterrupt:
    print("interrupted", flush=True)
try:
    meshing.box((0.1, 0.1, 0.1), 0.05)  # a second gmsh model while the first still meshes: refused
except meshing.MeshError as e:
    print("refused" if "still meshing" in str(e) else f"other error: {e}", flush=True)
sys.exit(0)
"""


def test_exit_while_gmsh_still_meshes_skips_finalizing():
    # Contract (docs/scenes.md): a process that exits while the interrupted gmsh thread still meshes ends
    # at once with status 130 and runs no exit handlers, since the C library's exit handlers under a
    # running gmsh could crash it (SIGSEGV in 3 of 25 such exits before). The child's own handler, its
    # sys.exit(0) and the meshing (over 60 s) would all show if the exit were the ordinary one. Before it
    # the child asks for another mesh, which must be refused while gmsh still meshes the first.
    p = subprocess.Popen([sys.executable, "-c", CHILD_EXIT], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert p.stdout is not None and p.stdout.readline().strip() == "meshing"
    time.sleep(3.0)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=900)
    assert out.split() == ["interrupted", "refused"] and p.returncode == 130, (out, err, p.returncode)

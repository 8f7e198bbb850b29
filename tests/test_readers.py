"""The output opens in the readers users have: VTK's own XML readers (what
ParaView uses) for the frames and the contact network, h5py for the
checkpoints, and a video decoder (FFmpeg, through PyAV) for the movie."""
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from demps.checkpoint import list_checkpoints, read_checkpoint
from demps.output import read_pvd, read_pvd_static, read_vtu

pytest.importorskip("demps._core")
vtk = pytest.importorskip("vtk")

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def mud_run(tmp_path_factory):
    """The default case to just after impact (bonds broken, contacts on)."""
    out = tmp_path_factory.mktemp("readers") / "mud"
    r = subprocess.run([sys.executable, "-m", "demps", "run", str(ROOT / "cases/mud_drop.toml"),
                        "--end", "0.15", "--out", str(out), "--quiet"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return out


def _vtk_read(path: Path):
    r = vtk.vtkXMLUnstructuredGridReader()
    r.SetFileName(str(path))
    r.Update()
    assert r.GetErrorCode() == 0, path
    return r.GetOutput()


def _arrays(data) -> dict:
    from vtk.util.numpy_support import vtk_to_numpy

    return {data.GetArrayName(i): vtk_to_numpy(data.GetArray(i))
            for i in range(data.GetNumberOfArrays())}


def test_vtk_reads_every_frame_with_its_points_arrays_and_time(mud_run):
    from vtk.util.numpy_support import vtk_to_numpy

    t = vtk.vtkXMLFileReadTester()
    t.SetFileName(str(mud_run / "particles.pvd"))
    assert t.TestReadFile() and t.GetFileDataType() == "Collection"
    frames = read_pvd(mud_run / "particles.pvd")
    assert len(frames) == 76
    # the 624 wall and dummy particles once, in the static file the .pvd
    # lists beside every frame; each frame the 583 others (zlib-compressed)
    static = _vtk_read(read_pvd_static(mud_run / "particles.pvd"))
    assert static.GetNumberOfPoints() == static.GetNumberOfCells() == 624
    assert set(np.unique(_arrays(static.GetPointData())["kind"])) == {1, 2}
    for time, path in frames[::15] + frames[-1:]:
        grid = _vtk_read(path)
        ours = read_vtu(path)  # the frame and the static particles after it
        assert grid.GetNumberOfPoints() == grid.GetNumberOfCells() == 583
        assert np.array_equal(np.vstack([vtk_to_numpy(g.GetPoints().GetData())
                                         for g in (grid, static)]), ours.points)
        arrays = _arrays(grid.GetPointData())
        fixed = _arrays(static.GetPointData())
        assert sorted(arrays) == sorted(ours.point_data)
        for k, v in arrays.items():
            assert np.array_equal(np.concatenate([v, fixed[k]]), ours.point_data[k]), k
        assert ours.point_data["velocity"].shape == (1207, 3)
        fields = _arrays(grid.GetFieldData())
        assert fields["TimeValue"][0] == time and fields["StaticPoints"][0] == 624


def test_vtk_reads_the_contact_network(mud_run):
    t = vtk.vtkXMLFileReadTester()
    t.SetFileName(str(mud_run / "contacts.pvd"))
    assert t.TestReadFile() and t.GetFileDataType() == "Collection"
    _, last = read_pvd(mud_run / "contacts.pvd")[-1]
    grid = _vtk_read(last)
    cells = _arrays(grid.GetCellData())
    assert {"normal_force", "tangential_force", "bonded", "with_wall"} <= set(cells)
    n = grid.GetNumberOfCells()
    assert n > 30 and grid.GetNumberOfPoints() == 2 * n
    assert grid.GetCellType(0) == vtk.VTK_LINE
    assert 0 < cells["bonded"].sum() < 90  # some of the lump's bonds have broken


def test_checkpoints_open_with_h5py(mud_run):
    # the newest two: the packed one of the last output time before the
    # end (demps.checkpoint reads it), and the end's, in HDF5
    packed, ck = list_checkpoints(mud_run)
    assert packed.suffix == ".ckpt" and ck.suffix == ".h5"
    assert read_checkpoint(packed).step == 592
    with h5py.File(ck, "r") as f:
        assert f.attrs["format"] == "demps-checkpoint" and f.attrs["kind"] == "end"
        assert f["state/particles.position"].shape == (1207, 2)
        assert f["state/dem.position"].shape == (37, 2)
        assert f.attrs["step"] == 600 and abs(f.attrs["time"] - 0.15) < 1e-12


def test_the_movie_opens_in_a_video_reader(mud_run):
    av = pytest.importorskip("av")
    r = subprocess.run([sys.executable, "-m", "demps", "plot", str(mud_run), "--movie",
                        "--frames", "60,61,62,63,64,65,66,67,68,69,70,71", "--fps", "12"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    mp4 = mud_run / "plots" / "pressure.mp4"
    assert str(mp4) in r.stdout
    with av.open(str(mp4)) as c:
        video = c.streams.video[0]
        frames = [f.to_ndarray(format="rgb24") for f in c.decode(video=0)]
        assert float(video.average_rate) == 12
    assert len(frames) == 12
    h, w, _ = frames[0].shape
    assert w > 300 and h > 100 and w % 2 == h % 2 == 0
    # The lump moves: consecutive pictures differ.
    assert np.abs(frames[-1].astype(int) - frames[0].astype(int)).mean() > 0.1

"""Users' object models made quiet and loadable (graspdiagram.data.model_prep): hand-made bad
models, what their copies hold, the one warning line naming each problem, and a render of the
copies in which Drake's VTK renderer prints nothing."""

import os
import re
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from graspdiagram.commands.imitation import _user_models
from graspdiagram.commands.options import Output
from graspdiagram.data import meshes
from graspdiagram.data.model_prep import prepare_model
from graspdiagram.errors import ModelFileError
from graspdiagram.station.objects import objects_dir

REPO = Path(__file__).resolve().parent.parent

# A 4 cm cube of quads: 3-component UVs (one w that is not 0), no normals.
CUBE = """\
o cube
v -0.02 -0.02 0
v 0.02 -0.02 0
v 0.02 0.02 0
v -0.02 0.02 0
v -0.02 -0.02 0.04
v 0.02 -0.02 0.04
v 0.02 0.02 0.04
v -0.02 0.02 0.04
vt 0 0 0
vt 1 0 0
vt 1 1 0.5
vt 0 1 0
f 1/1 4/4 3/3 2/2
f 5/1 6/2 7/3 8/4
f 1/1 2/2 6/3 5/4
f 2/1 3/2 7/3 6/4
f 3/1 4/2 8/3 7/4
f 4/1 1/2 5/3 8/4
"""

# What VTK and Drake print about such files (checked absent after preparation).
NOISE = re.compile(r"vtk|3D texture maps|not found|Failed to load material|texture image|WARNING:drake|ERROR",
                   re.IGNORECASE)


def _sdf(path: Path, mesh: str, inertia: bool = True) -> Path:
    inertial = ("<inertial><mass>0.1</mass><inertia><ixx>3e-5</ixx><iyy>3e-5</iyy><izz>3e-5</izz>"
                "<ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia></inertial>") if inertia else ""
    path.write_text(f'<?xml version="1.0"?>\n<sdf version="1.9"><model name="{path.stem}"><link name="body">'
                    f'{inertial}<visual name="v"><geometry><mesh><uri>{mesh}</uri></mesh></geometry></visual>'
                    '<collision name="c"><geometry><box><size>0.04 0.04 0.04</size></box></geometry></collision>'
                    "</link></model></sdf>\n")
    return path


def _bad_models(root: Path, normals: bool = False) -> dict[str, Path]:
    """Hand-made bad models in root: `normals` adds flat normals (so that the unprepared files
    load at all, to show the noise they make)."""
    root.mkdir(parents=True, exist_ok=True)

    def obj(name: str, header: str, footer: str = "") -> None:
        (root / name).write_text(header + CUBE + footer)
        if normals:
            meshes.add_obj_normals(root / name, root / name)

    # A material file that does not exist, and a material it would have defined.
    obj("nomtl.obj", "mtllib missing.mtl\nusemtl wood\n")
    # A library whose texture is missing, and a material it does not define.
    (root / "notex.mtl").write_text("newmtl skin\nKd 0.8 0.2 0.2\nmap_Kd textures/missing.png\n")
    obj("notex.obj", "mtllib notex.mtl\nusemtl skin\n", "usemtl nosuch\nf 1/1 3/3 5/1\n")
    # A JPEG texture (VTK reads every texture as PNG) and a corrupt PNG (libpng may crash).
    rgb = np.random.default_rng(0).integers(0, 255, (16, 16, 3), dtype=np.uint8)
    cv2.imwrite(str(root / "photo.jpg"), rgb)
    (root / "jpeg.mtl").write_text("newmtl skin\nKd 1 1 1\nmap_Kd photo.jpg\n")
    obj("jpeg.obj", "mtllib jpeg.mtl\nusemtl skin\n")
    models = {n: _sdf(root / f"{n}.sdf", f"{n}.obj") for n in ("nomtl", "notex", "jpeg")}
    # Gazebo's elements, which Drake's parser warns about one by one.
    meshes.write_obj(root / "plain.obj", meshes.box(0.04, 0.04, 0.04), "plain", (0.5, 0.5, 0.5))
    gazebo = _sdf(root / "gazebo.sdf", "plain.obj").read_text().replace(
        "</geometry></visual>", "</geometry><material><script><uri>file://media/materials/scripts/gazebo.material</uri>"
        "<name>Gazebo/Grey</name></script></material>"
        "<cast_shadows>1</cast_shadows></visual>").replace("</link>", '<sensor name="s" type="contact"/></link>'
                                                           '<plugin name="p" filename="libp.so"/>')
    (root / "gazebo.sdf").write_text(gazebo)
    models["gazebo"] = root / "gazebo.sdf"
    if not normals:
        (root / "broken.png").write_bytes(b"\x89PNG\r\n\x1a\nxxxxgarbage")
        (root / "corrupt.mtl").write_text("newmtl skin\nKd 1 1 1\nmap_Kd broken.png\n")
        obj("corrupt.obj", "mtllib corrupt.mtl\nusemtl skin\n")
        models["corrupt"] = _sdf(root / "corrupt.sdf", "corrupt.obj")
    return models


def _clean_model(root: Path) -> Path:
    root.mkdir(parents=True, exist_ok=True)
    meshes.write_obj(root / "block.obj", meshes.box(0.04, 0.03, 0.02), "block", (0.3, 0.5, 0.7))
    return _sdf(root / "block.sdf", "block.obj")


def test_a_prepared_copy_has_no_dangling_references_3d_uvs_or_missing_normals(tmp_path):
    models = _bad_models(tmp_path / "src")
    for name, path in models.items():
        copy = prepare_model(path, cache=tmp_path / "cache").path
        assert copy.name == f"{name}.sdf" and copy.is_file()
        if name == "gazebo":
            assert not re.search("plugin|sensor|script|cast_shadows", copy.read_text())
            continue
        obj = (copy.parent / f"{name}.obj").read_text()
        lines = obj.splitlines()
        assert not [ln for ln in lines if ln.startswith("vt ") and len(ln.split()) != 3], name
        faces = [ln.split()[1:] for ln in lines if ln.startswith("f ")]
        assert len(faces) >= 6 and all(c.count("/") == 2 and c.split("/")[2] for f in faces for c in f), name
        for ln in lines:  # each kept library exists and defines each kept material
            if ln.startswith("mtllib "):
                assert (copy.parent / ln.split()[1]).is_file(), name
        used = {ln.split()[1] for ln in lines if ln.startswith("usemtl ")}
        defined = {ln.split()[1] for p in copy.parent.glob("*.mtl") for ln in p.read_text().splitlines()
                   if ln.startswith("newmtl ")}
        assert used <= defined, name
        for mtl in copy.parent.glob("*.mtl"):
            for ln in mtl.read_text().splitlines():
                if ln.startswith("map_Kd "):
                    image = copy.parent / ln.split()[-1]
                    assert image.read_bytes().startswith(b"\x89PNG"), (name, ln)
                    assert cv2.imread(str(image)) is not None


def test_the_warning_names_each_problem_and_a_clean_model_gets_none(tmp_path):
    models = _bad_models(tmp_path / "src")
    warnings = {n: prepare_model(p, cache=tmp_path / "cache").warning() for n, p in models.items()}
    assert warnings["nomtl"].startswith("warning: model nomtl: ignored the missing material file missing.mtl, "
                                        "3-component texture coordinates in nomtl.obj (kept u, v)")
    assert "added normals to nomtl.obj" in warnings["nomtl"]
    assert "wood" not in warnings["nomtl"]  # a missing library explains its materials
    assert "the missing texture image textures/missing.png (named in notex.mtl)" in warnings["notex"]
    assert "the material 'nosuch' that no .mtl file of notex.obj defines" in warnings["notex"]
    assert "converted the JPEG texture image photo.jpg to 8-bit PNG" in warnings["jpeg"]
    assert "ignored the unreadable texture image broken.png" in warnings["corrupt"]
    assert warnings["gazebo"] == ("warning: model gazebo: ignored the SDFormat elements Drake does not read "
                                  "(<cast_shadows>, <plugin>, <script>, <sensor>)")
    assert all(w.count("\n") == 0 for w in warnings.values())
    assert prepare_model(_clean_model(tmp_path / "clean"), cache=tmp_path / "cache").warning() is None
    assert prepare_model(objects_dir() / "mug" / "mug.sdf", cache=tmp_path / "cache").warning() is None


def test_a_urdf_with_undefined_or_missing_parts_and_no_inertia_loads_and_falls(tmp_path):
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.systems.analysis import Simulator

    src = tmp_path / "src"
    src.mkdir()
    tri = np.array([[[0, 0, 0], [0.04, 0, 0], [0, 0.04, 0]], [[0, 0, 0], [0, 0.04, 0], [0, 0, 0.04]]], "<f4")
    rows = b"".join(np.zeros(3, "<f4").tobytes() + t.tobytes() + b"\0\0" for t in tri)
    (src / "shape.stl").write_bytes(b"\0" * 80 + np.uint32(len(tri)).tobytes() + rows)
    (src / "shape.urdf").write_text(
        '<?xml version="1.0"?>\n<robot name="shape"><material name="skin"><color rgba="1 0 0 1"/>'
        '<texture filename="gone.png"/></material><link name="shape"><visual><geometry>'
        '<mesh filename="shape.stl"/></geometry><material name="undefined_red"/></visual><collision><geometry>'
        '<mesh filename="shape.stl"/></geometry></collision></link>'
        '<transmission name="t"><type>x</type></transmission></robot>\n')
    prepared = prepare_model(src / "shape.urdf", cache=tmp_path / "cache")
    warning = prepared.warning()
    assert "the material 'undefined_red' that the URDF defines nowhere" in warning
    assert "converted the STL mesh shape.stl to OBJ" in warning
    assert "added an inertia to link 'shape' (a 0.1 kg solid box of its size)" in warning
    assert "ignored the URDF's <transmission> elements, the missing texture image gone.png" in warning
    plant = MultibodyPlant(time_step=1e-3)
    (model,) = Parser(plant).AddModels(str(prepared.path))
    plant.Finalize()
    simulator = Simulator(plant)
    simulator.AdvanceTo(0.1)  # throws for a massless body
    body = plant.GetBodyByName("shape", model)
    assert plant.EvalBodyPoseInWorld(simulator.get_context(), body).translation()[2] < -0.03


def test_a_loose_obj_becomes_a_one_link_model_named_as_given(tmp_path):
    (tmp_path / "scan.obj").write_text(CUBE)
    prepared = prepare_model(tmp_path / "scan.obj", name="kitchen_scan", cache=tmp_path / "cache")
    assert prepared.path.name == "kitchen_scan.sdf"
    assert "made a one-link model of the loose mesh" in prepared.warning()
    assert "<collision" in prepared.path.read_text()


def test_the_copy_is_reused_until_a_source_file_changes(tmp_path):
    path = _bad_models(tmp_path / "src")["notex"]
    first = prepare_model(path, cache=tmp_path / "cache")
    stamp = first.path.stat().st_mtime_ns
    again = prepare_model(path, cache=tmp_path / "cache")
    assert (again.path, again.notes) == (first.path, first.notes) and again.path.stat().st_mtime_ns == stamp
    (tmp_path / "src" / "textures").mkdir()  # the texture appears: the copy is rebuilt with it
    cv2.imwrite(str(tmp_path / "src" / "textures" / "missing.png"), np.zeros((4, 4, 3), np.uint8))
    rebuilt = prepare_model(path, cache=tmp_path / "cache")
    assert "missing texture image" not in rebuilt.warning()
    assert (rebuilt.path.parent / "textures" / "missing.png").is_file()


def test_unusable_models_are_refused_with_the_file_named(tmp_path):
    _sdf(tmp_path / "gone.sdf", "meshes/gone.obj")
    with pytest.raises(ModelFileError, match="visual mesh meshes/gone.obj does not exist"):
        prepare_model(tmp_path / "gone.sdf", cache=tmp_path / "cache")
    (tmp_path / "scene.dae").write_text("<COLLADA/>")
    _sdf(tmp_path / "dae.sdf", "scene.dae")
    with pytest.raises(ModelFileError, match=r"none of its visual meshes can be rendered \(scene.dae\)"):
        prepare_model(tmp_path / "dae.sdf", cache=tmp_path / "cache")


def test_the_imitation_bench_prints_one_warning_line_per_model_that_needed_changes(tmp_path, capsys):
    folder = tmp_path / "models"
    _bad_models(folder / "bad")
    _clean_model(folder / "clean")
    paths = _user_models(folder, Output(None))
    lines = capsys.readouterr().out.splitlines()
    assert len(paths) == 6 and all(Path(p).is_file() for p in paths)
    assert sorted(ln.split(":")[1].strip() for ln in lines) == [
        "model corrupt", "model gazebo", "model jpeg", "model nomtl", "model notex"]


RENDER = """
import sys
import numpy as np
from pydrake.math import RigidTransform
from graspdiagram.geometry import look_at
from graspdiagram.station.scene import default_still_camera, render_tabletop

paths = sys.argv[1:]
objects = [(p, RigidTransform([0.45 + 0.06 * i, 0.0, 0.0])) for i, p in enumerate(paths)]
images = render_tabletop(objects, look_at(np.array([0.55, 0.35, 0.35]), np.array([0.55, 0.0, 0.0])),
                         camera=default_still_camera(160, 120))
print("seen", len(set(np.unique(images.label)) & set(images.labels.values())))
"""


def _render(paths: list[Path], tmp_path: Path) -> subprocess.CompletedProcess:
    """One frame of the station's renderer in a child process: VTK prints from C++."""
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.run([sys.executable, "-c", RENDER, *map(str, paths)], capture_output=True, text=True,
                          env=env, cwd=tmp_path, timeout=120)


def test_the_renderer_prints_nothing_about_prepared_copies(tmp_path):
    raw = _bad_models(tmp_path / "raw", normals=True)
    before = _render(list(raw.values()), tmp_path)
    assert before.returncode == 0, before.stderr
    assert "3D texture maps currently are not supported!" in before.stderr  # what the issue saw
    assert "missing.mtl" in before.stderr and "missing.png" in before.stderr
    assert "Ignoring unsupported SDFormat element in model: plugin" in before.stderr
    prepared = [prepare_model(p, cache=tmp_path / "cache").path for p in _bad_models(tmp_path / "src").values()]
    after = _render(prepared, tmp_path)
    assert after.returncode == 0, after.stderr
    assert not NOISE.search(after.stderr), after.stderr
    assert f"seen {len(prepared)}" in after.stdout  # every object is in the picture

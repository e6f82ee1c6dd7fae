"""Synthetic classes, the batch renderer and the FSS-1000 layout."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from graspdiagram.data import meshes
from graspdiagram.data.fss import load_pair, masked_crop, scan_fss, split_classes
from graspdiagram.data.model_files import discover_models
from graspdiagram.data.model_mirror import mirror_models
from graspdiagram.data.render import RenderConfig, render_models
from graspdiagram.data.synth_classes import GENERATOR_VERSION, families, make_class, texture_image
from graspdiagram.data.synthesize import synthesize_dataset
from graspdiagram.errors import GraspDiagramError, ModelFileError

V2_FINGERPRINT = "21b47356909898df324351a726bfabfea430a567b3d1cb482191078f9f742e2f"


def test_classes_are_deterministic_and_seeded():
    a, b, c = make_class(5, seed=1), make_class(5, seed=1), make_class(5, seed=2)
    assert a.name == b.name
    np.testing.assert_array_equal(a.parts[0].mesh.vertices, b.parts[0].mesh.vertices)
    assert a.parts[0].material == b.parts[0].material
    assert (a.family, len(a.parts)) != (c.family, len(c.parts)) or not np.array_equal(
        a.parts[0].mesh.vertices, c.parts[0].mesh.vertices)


def test_meshes_are_closed_outward_and_every_family_appears():
    seen = set()
    for i in range(150):
        spec = make_class(i, seed=0)
        seen.add(spec.family)
        for part in spec.parts:
            m = part.mesh
            assert m.signed_volume() > 0, spec.name
            tri = m.vertices[m.faces]
            face_n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            agree = np.einsum("ij,ij->i", face_n, m.normals[m.faces].mean(axis=1)) >= 0
            assert agree.mean() > 0.98, (spec.name, part.name)  # winding matches the normals
            assert np.all((m.uvs >= -1e-9) & (m.uvs <= 1 + 1e-9))
            size = np.ptp(m.vertices, axis=0).max()
            assert 0.005 < size < 0.6
    assert seen == set(families())


def test_box_faces_wound_outward():
    m = meshes.box(1.0, 2.0, 3.0)
    tri = m.vertices[m.faces]
    face_n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    centre_dir = tri.mean(axis=1)
    assert (np.einsum("ij,ij->i", face_n, centre_dir) > 0).all()


def test_textures_have_two_colours():
    spec = next(s for s in (make_class(i, 0) for i in range(100))
                if any(p.material.kind == "stripes" for p in s.parts))
    mat = next(p.material for p in spec.parts if p.material.kind == "stripes")
    img = texture_image(mat)
    assert img.shape == (128, 128, 3) and len(np.unique(img.reshape(-1, 3), axis=0)) == 2


@pytest.fixture(scope="module")
def tiny_synth(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("synth")
    report = synthesize_dataset(root, classes=4, images=3, seed=5,
                                render_config=RenderConfig(image_size=64), progress=False)
    assert len(report.rendered) == 4 and not report.skipped
    return root


def test_synth_writes_fss_layout_with_masks(tiny_synth):
    classes = scan_fss(tiny_synth)
    assert [c.name for c in classes] == [make_class(i, 5).name for i in range(4)]
    for c in classes:
        assert [p.name for p in c.images] == ["1.jpg", "2.jpg", "3.jpg"]
        for img, msk in zip(c.images, c.masks):
            rgb, mask = load_pair(img, msk)
            assert rgb.shape == (64, 64, 3) and mask.shape == (64, 64)
            assert 0.01 < mask.mean() < 0.9  # the object is there, and not everywhere
            crop, cmask = masked_crop(rgb, mask)
            assert (crop[~cmask] == 0).all()
    manifest = json.loads((tiny_synth / "render_manifest.json").read_text())
    assert manifest["generator_version"] == GENERATOR_VERSION and manifest["generator_seed"] == 5
    # The models are kept beside the images, outside the class list.
    assert (tiny_synth / "_models" / classes[0].name / f"{classes[0].name}.sdf").is_file()


def test_views_of_a_class_differ(tiny_synth):
    c = scan_fss(tiny_synth)[0]
    m1, m2 = (load_pair(i, m)[1] for i, m in zip(c.images[:2], c.masks[:2]))
    assert (m1 != m2).mean() > 0.01


def test_rerun_keeps_complete_classes(tiny_synth):
    report = synthesize_dataset(tiny_synth, classes=4, images=3, seed=5,
                                render_config=RenderConfig(image_size=64), progress=False)
    assert len(report.reused) == 4 and not report.rendered


def test_render_folder_of_urdf_sdf_obj_with_a_broken_model(tmp_path):
    import pybullet_data

    src = Path(pybullet_data.getDataPath()) / "random_urdfs"
    models = tmp_path / "models"
    for name in ("000", "001"):  # URDFs whose OBJs have no normals
        shutil.copytree(src / name, models / name)
    loose = models / "loose"
    loose.mkdir()
    meshes.write_obj(loose / "ring.obj", meshes.torus(0.05, 0.015), "ring", (0.9, 0.6, 0.1))
    broken = models / "broken"
    broken.mkdir()
    (broken / "broken.urdf").write_text('<robot name="b"><link name="l"><visual><geometry>'
                                        '<mesh filename="missing.obj"/></geometry></visual></link></robot>')
    found = discover_models(models)
    assert sorted(m.name for m in found) == ["000", "001", "broken", "ring"]
    out = tmp_path / "out"
    report = render_models(found, models, out, RenderConfig(image_size=64, images_per_model=2),
                           progress=False)
    assert sorted(report.rendered) == ["000", "001", "ring"]
    assert "broken" in report.skipped and "missing.obj" in report.skipped["broken"]
    assert [c.name for c in scan_fss(out)] == ["000", "001", "ring"]
    assert not (src / "000" / "000.obj").read_text().count("vn ")  # the source is untouched


def test_discovery_names_each_model_once_and_skips_meshes_of_described_models(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "cup.urdf").write_text("<robot/>")
    (tmp_path / "a" / "cup.obj").write_text("v 0 0 0\n")  # the URDF's mesh, not a model of its own
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "cup.sdf").write_text("<sdf/>")  # the same stem again
    (tmp_path / "loose").mkdir()
    (tmp_path / "loose" / "odd name!.obj").write_text("v 0 0 0\n")
    (tmp_path / ".hidden").mkdir()
    (tmp_path / ".hidden" / "x.urdf").write_text("<robot/>")
    found = {m.name: m.path.relative_to(tmp_path).as_posix() for m in discover_models(tmp_path)}
    assert found == {"a_cup": "a/cup.urdf", "b_cup": "b/cup.sdf", "odd_name": "loose/odd name!.obj"}
    with pytest.raises(ModelFileError, match="does not exist"):
        discover_models(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ModelFileError, match="no .urdf, .sdf or .obj"):
        discover_models(tmp_path / "empty")


def test_the_mirror_is_loadable_and_leaves_the_source_alone(tmp_path):
    src = tmp_path / "src"
    (src / "thing").mkdir(parents=True)
    urdf = ('<robot name="t" xmlns:drake="http://drake.mit.edu"><link name="l"><visual><geometry>'
            '<drake:capsule radius="0.01" length="0.1"/></geometry></visual><collision><geometry>'
            '<mesh filename="hull.vtk"/></geometry></collision></link></robot>')
    (src / "thing" / "thing.urdf").write_text(urdf)
    (src / "thing" / "texture.png").write_bytes(b"png")
    (src / "loose").mkdir()
    meshes.write_obj(src / "loose" / "ring.obj", meshes.torus(0.05, 0.015), "ring", (0.9, 0.6, 0.1))
    bare = (src / "loose" / "ring.obj").read_text()
    (src / "loose" / "ring.obj").write_text("".join(l for l in bare.splitlines(True) if not l.startswith("vn ")))
    mirrored = {m.name: m.path for m in mirror_models(src, discover_models(src), tmp_path / "dest")}
    copy = mirrored["thing"].read_text()
    assert "<collision" not in copy and "drake:capsule" in copy
    assert (tmp_path / "dest" / "thing" / "texture.png").is_symlink()
    assert mirrored["ring"].suffix == ".sdf" and "ring.obj" in mirrored["ring"].read_text()
    assert "vn " in (tmp_path / "dest" / "loose" / "ring.obj").read_text()
    assert (src / "thing" / "thing.urdf").read_text() == urdf
    assert "vn " not in (src / "loose" / "ring.obj").read_text()


def test_render_keeps_drake_extension_geometry(tmp_path):
    """The shipped banana is made of <drake:capsule> visuals; the copy written without
    collisions must keep the "drake:" prefix, or Drake finds no visual geometry in it."""
    objects = Path(__file__).resolve().parents[1] / "models" / "objects"
    models = tmp_path / "models"
    shutil.copytree(objects / "banana", models / "banana")
    assert "<drake:capsule>" in (models / "banana" / "banana.sdf").read_text()
    report = render_models(discover_models(models), models, tmp_path / "out",
                           RenderConfig(image_size=64, images_per_model=2), progress=False)
    assert report.rendered == ["banana"] and not report.skipped


def test_loader_ignores_non_class_folders_and_reports_empty(tmp_path):
    with pytest.raises(ModelFileError):
        scan_fss(tmp_path / "nope")
    (tmp_path / "_models").mkdir()
    (tmp_path / "empty").mkdir()
    with pytest.raises(ModelFileError, match="no classes"):
        scan_fss(tmp_path)


def test_split_is_seeded_and_disjoint():
    names = [f"k{i}" for i in range(50)]
    a, b = split_classes(names, 0.2, 4), split_classes(names, 0.2, 4)
    assert a == b and len(a.test) == 10 and not set(a.test) & set(a.train)
    assert split_classes(names, 0.2, 5).test != a.test


def _fingerprint(version: int, n: int = 12) -> str:
    import hashlib

    h = hashlib.sha256()
    for i in range(n):
        spec = make_class(i, 0, version)
        h.update(spec.name.encode())
        for part in spec.parts:  # to 0.1 mm, so the last bits of trigonometry do not matter
            h.update(np.rint(part.mesh.vertices * 1e4).astype(np.int64).tobytes())
    return h.hexdigest()


def test_generator_version_2_still_makes_the_shipped_weights_data():
    # The shipped models/cpcvv card names version 2 data. This fingerprint was taken with the
    # generator code from before version 3 existed (whose OBJ files for synth_v2_s0 the
    # version 2 path here still writes byte for byte).
    assert _fingerprint(2) == V2_FINGERPRINT
    specs = [make_class(i, 0, 2) for i in range(200)]
    assert all(s.family in families(2) and "warp" not in s.params and s.version == 2 for s in specs)
    assert "blob" not in families(2) and "blob" in families(3)
    with pytest.raises(ValueError, match="unknown generator version"):
        make_class(0, 0, 99)


def test_version_3_warps_a_share_of_classes_and_keeps_them_closed():
    specs = [make_class(i, 0, 3) for i in range(120)]
    warped = [s for s in specs if "warp" in s.params]
    assert 0.2 < len(warped) / len(specs) < 0.5
    assert {s.family for s in specs} == set(families(3))
    for s in warped:
        for part in s.parts:
            assert part.mesh.signed_volume() > 0, s.name


def test_warp_follows_the_map_and_refuses_a_fold():
    m = meshes.subdivided(meshes.box(0.2, 0.04, 0.04), max_edge=0.02)
    assert np.linalg.norm(m.vertices[m.faces] - np.roll(m.vertices[m.faces], 1, axis=1), axis=-1).max() <= 0.02
    assert m.signed_volume() == pytest.approx(0.2 * 0.04 * 0.04)
    R = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])
    turned = meshes.warped(m, lambda p: p @ R.T)
    np.testing.assert_allclose(turned.normals, m.normals @ R.T, atol=1e-6)

    def bend(p, radius=0.1):  # bend the bar's x axis around a circle in the x-y plane
        ang, r = p[:, 0] / radius, radius - p[:, 1]
        return np.stack([r * np.sin(ang), radius - r * np.cos(ang), p[:, 2]], -1)

    bent = meshes.warped(m, bend)
    tri = bent.vertices[bent.faces]
    face_n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert (np.einsum("ij,ij->i", face_n, bent.normals[bent.faces].mean(axis=1)) > 0).mean() > 0.99
    ends = bent.vertices[np.abs(m.vertices[:, 0]) > 0.099]
    assert ends[:, 1].min() > 0.015  # both ends now curve up, away from the straight bar
    with pytest.raises(ValueError, match="folds"):
        meshes.warped(m, lambda p: p * np.array([-1.0, 1, 1]))


def test_star_surface_of_constant_radius_is_a_sphere():
    m = meshes.star_surface(lambda d: np.full(d.shape[:-1], 0.05), nu=96, nv=64)
    assert m.signed_volume() == pytest.approx(4 / 3 * np.pi * 0.05 ** 3, rel=0.01)
    np.testing.assert_allclose(np.linalg.norm(m.vertices, axis=1), 0.05)


def test_resuming_with_another_generator_version_is_refused(tiny_synth):
    before = sorted(p for p in tiny_synth.rglob("*"))
    with pytest.raises(GraspDiagramError, match="generator version 2 seed 5, not version 3"):
        synthesize_dataset(tiny_synth, classes=5, images=3, seed=5, version=3, progress=False)
    with pytest.raises(GraspDiagramError, match="seed 5"):
        synthesize_dataset(tiny_synth, classes=5, images=3, seed=6, progress=False)
    assert sorted(p for p in tiny_synth.rglob("*")) == before

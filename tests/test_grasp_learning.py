"""Single-demo learning: crop datasets, the network's shape and ranges, training, Reptile."""

import cv2
import numpy as np
import pytest
import torch

from graspdiagram.learning.grasp_dataset import DatasetConfig, crop_at, make_crop_set, to_tensor
from graspdiagram.learning.grasp_net import CROP, GraspNet, GraspNetConfig, angle_from_outputs, cell_centers
from graspdiagram.learning.grasp_train import TrainConfig, accuracy, grasp_loss, train_grasp_net
from graspdiagram.learning.grasp_weights import load_grasp_net, save_grasp_net
from graspdiagram.learning.reptile import ReptileConfig, reptile_init
from graspdiagram.errors import ModelFileError
from graspdiagram.perception.grasp_net_system import analyse
from tests.grasp_fixtures import synthetic_frame

SMALL = DatasetConfig(positives=384, negatives=384)


def test_crop_shapes_and_balanced_labels():
    crops = make_crop_set(synthetic_frame(), config=SMALL, seed=3)
    assert crops.images.shape == (768, CROP, CROP, 3) and crops.images.dtype == np.uint8
    assert crops.quality.sum() == 384
    targets = crops.targets()
    assert targets.shape == (768, 3)
    assert np.all(np.abs(crops.angle[crops.quality == 1]) <= np.pi / 2)


def test_a_rotated_crop_is_labelled_with_its_rotation():
    frame = synthetic_frame("bar")
    crops = make_crop_set(frame, config=DatasetConfig(positives=64, negatives=0, jitter_px=0.0), seed=5)
    upright = crop_at(frame, ((640 - 1) / 2, (480 - 1) / 2), 0.0)
    for image, theta in zip(crops.images[:8], crops.angle[:8]):
        # Turning the crop back by its label recovers the upright crop (up to the borders).
        M = cv2.getRotationMatrix2D(((CROP - 1) / 2, (CROP - 1) / 2), -np.degrees(theta), 1.0)
        back = cv2.warpAffine(image, M, (CROP, CROP))
        inner = slice(40, 88)
        error = np.abs(back[inner, inner].astype(float) - upright[inner, inner].astype(float)).mean()
        assert error < 12.0, f"label {np.degrees(theta):.0f} deg does not undo the crop's rotation"


def test_a_crop_labelled_theta_shows_the_object_turned_counter_clockwise():
    frame = synthetic_frame("bar")  # bar along +u
    crop = crop_at(frame, ((640 - 1) / 2, (480 - 1) / 2), np.radians(30))
    ys, xs = np.nonzero(crop[:, :, 0] > 180)
    slope = np.polyfit(xs - xs.mean(), ys - ys.mean(), 1)[0]
    # Counter-clockwise as displayed (v down) is a negative slope in (u, v).
    assert slope == pytest.approx(-np.tan(np.radians(30)), abs=0.1)


def test_network_shapes_and_output_ranges():
    net = GraspNet()
    with torch.inference_mode():
        crop_out = net(torch.rand(4, 3, CROP, CROP))
        frame_out = net(torch.rand(1, 3, 480, 640) * 4 - 2)  # also far outside [0, 1]
    assert crop_out.shape == (4, 3, 1, 1)
    assert frame_out.shape == (1, 3, 23, 33)  # the paper's 3 x 23 x 33 for 640 x 480
    q, c, s = frame_out[0]
    assert q.min() >= 0 and q.max() <= 1
    assert c.min() >= -1 and c.max() <= 1 and s.min() >= -1 and s.max() <= 1
    paper = GraspNet(GraspNetConfig(cos_range="paper"))
    with torch.inference_mode():
        assert paper(torch.rand(2, 3, 200, 200))[:, 1].min() >= 0.0


def test_architecture_matches_the_paper():
    convs = [m for m in GraspNet().modules() if isinstance(m, torch.nn.Conv2d)]
    assert [(c.out_channels, c.kernel_size, c.stride) for c in convs[:4]] == [
        (8, (5, 5), (2, 2)), (8, (5, 5), (2, 2)), (16, (5, 5), (2, 2)), (16, (5, 5), (2, 2))]
    assert all(c.kernel_size == (1, 1) for c in convs[4:]) and len(convs) == 6


def test_angle_decoding():
    for theta in np.radians([-80, -30, 0, 10, 45, 89]):
        assert angle_from_outputs(np.cos(2 * theta), np.sin(2 * theta)) == pytest.approx(theta)
    u, v = cell_centers(23, 33)
    assert len(u) == 33 and len(v) == 23 and u[1] - u[0] == 16


def test_short_training_separates_positives_from_negatives(trained_bar):
    frame, net, result, val = trained_bar
    assert result.history[-1]["loss"] < result.history[0]["loss"]
    assert accuracy(net, val) > 0.9
    activation = analyse(net, frame)
    assert activation.peak_quality > 0.9
    assert np.linalg.norm(activation.peak_uv - [319.5, 239.5]) <= 16  # within a cell of the object
    far = analyse(net, synthetic_frame("none", color=(150, 130, 110)))  # the table alone
    assert far.peak_quality < 0.5


def test_weights_round_trip_through_safetensors(trained_bar, tmp_path):
    _, net, _, _ = trained_bar
    path = save_grasp_net(tmp_path / "w.safetensors", net, {"demo_id": 7})
    loaded, info = load_grasp_net(path)
    assert info["demo_id"] == 7
    x = torch.rand(1, 3, 200, 240)
    with torch.inference_mode():
        assert torch.allclose(net(x), loaded(x), atol=1e-6)


def test_loading_bad_weights_is_a_clear_error(tmp_path):
    with pytest.raises(ModelFileError, match="do not exist"):
        load_grasp_net(tmp_path / "missing.safetensors")
    bad = tmp_path / "bad.safetensors"
    bad.write_bytes(b"not a tensor file")
    with pytest.raises(ModelFileError, match="not a readable safetensors"):
        load_grasp_net(bad)


EARLIER = [("bar", (200, 40, 40)), ("L", (40, 160, 60)), ("ring", (40, 60, 200))]


def _fixed_steps(iterations: int, seed: int) -> TrainConfig:
    """Exactly `iterations` Adam steps (no early stop), deterministic in fp32."""
    return TrainConfig(iterations=iterations, eval_every=10**6, batch_size=64, seed=seed,
                       early_stop_accuracy=None, bf16="off")


@torch.inference_mode()
def _loss_on(net: GraspNet, crops) -> float:
    net.eval()
    pred = net(to_tensor(crops.images))[:, :, 0, 0]
    return float(grasp_loss(pred, torch.from_numpy(crops.targets())))


def _weights(state: dict) -> dict:
    names = {name for name, _ in GraspNet().named_parameters()}
    return {k: v for k, v in state.items() if k in names}


def test_reptile_init_adapts_to_a_new_demonstration_faster_than_random_or_single_object_pretraining():
    tasks = [make_crop_set(synthetic_frame(s, c, seed=i), config=SMALL, seed=i) for i, (s, c) in enumerate(EARLIER)]
    config = ReptileConfig(meta_iterations=40, inner_steps=5, batch_size=64, seed=0, bf16="off")
    reptile = reptile_init(tasks, config)
    # The same number of gradient steps spent on one earlier object instead of meta-learning.
    one_object, _ = train_grasp_net(tasks[0], None, _fixed_steps(config.meta_iterations * config.inner_steps, 0))
    inits = {"random": None, "one object": one_object.state_dict(), "reptile": reptile}
    new_demo = synthetic_frame("duck", (220, 200, 30), seed=9)  # a shape and colour Reptile never saw
    train = make_crop_set(new_demo, config=SMALL, seed=20)
    val = make_crop_set(new_demo, config=SMALL, seed=21)
    losses = {name: [] for name in inits}
    accuracies = {name: [] for name in inits}
    for seed in (1, 2):
        for name, state in inits.items():
            net, _ = train_grasp_net(train, None, _fixed_steps(20, seed), init_state=state)
            losses[name].append(_loss_on(net, val))
            accuracies[name].append(accuracy(net, val))
    # After the same 20 steps on the new demonstration, Reptile's held-out loss is lower for
    # every training seed than either baseline's best (measured: about 0.43-0.50 against 0.72-0.77).
    assert max(losses["reptile"]) < 0.85 * min(losses["random"] + losses["one object"]), losses
    assert min(accuracies["reptile"]) > 0.9, accuracies
    assert np.mean(accuracies["reptile"]) > np.mean(accuracies["random"]) + 0.05, accuracies
    assert np.mean(accuracies["reptile"]) > np.mean(accuracies["one object"]) + 0.05, accuracies


def test_the_meta_update_moves_the_weights_an_epsilon_step_toward_the_task_adapted_weights():
    task = make_crop_set(synthetic_frame("bar", (200, 40, 40)), config=SMALL, seed=0)
    torch.manual_seed(123)
    start = GraspNet().state_dict()

    def one_meta_step(epsilon: float) -> dict:
        config = ReptileConfig(meta_iterations=1, inner_steps=4, batch_size=64, meta_step=epsilon, seed=3, bf16="off")
        return _weights(reptile_init([task], config, init_state=start))

    adapted = one_meta_step(1.0)  # a full step lands on the inner loop's adapted weights
    moved = one_meta_step(0.25)
    theta = _weights(start)
    assert any(not torch.allclose(adapted[k], theta[k]) for k in theta)
    for k in theta:
        torch.testing.assert_close(moved[k], theta[k] + 0.25 * (adapted[k] - theta[k]), atol=1e-6, rtol=1e-5)
    # The adapted weights are adapted to the task: they fit it better than the start does.
    before, after = GraspNet(), GraspNet()
    before.load_state_dict(start)
    after.load_state_dict({**start, **adapted})
    assert _loss_on(after, task) < _loss_on(before, task)

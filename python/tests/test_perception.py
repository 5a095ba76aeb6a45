"""Heightmaps from numpy: the same function as the CLI's `heightmap --frame`, bit for bit."""

import numpy as np
import pytest

import form2fit


@pytest.fixture(scope="module")
def observation():
    return form2fit.Cell("fruits", seed=3).observe()


def frame_args(obs):
    return obs["depth"], obs["intensity"], obs["intrinsics"], obs["camera_pose"]


def test_heightmap_arrays_round_trip_with_shape_dtype_and_values():
    rng = np.random.default_rng(0)
    gray = rng.integers(0, 256, (360, 464), dtype=np.uint8)
    height = rng.uniform(0, 0.1, (360, 464)).astype(np.float32)
    hm = form2fit.Heightmap(gray, height)
    assert hm.shape == (360, 464)
    assert hm.gray.dtype == np.uint8 and hm.height.dtype == np.float32
    np.testing.assert_array_equal(hm.gray, gray)
    np.testing.assert_array_equal(hm.height, height)
    assert not hm.height.flags.writeable, "a view of the C++ heightmap, read-only"
    # Any layout in, the same values out.
    hm_t = form2fit.Heightmap(np.ascontiguousarray(gray.T).T, np.asfortranarray(height))
    np.testing.assert_array_equal(hm_t.height, height)
    ws = form2fit.Workspace()
    np.testing.assert_array_equal(hm.kit_half(ws).height, height[:, :232])
    np.testing.assert_array_equal(hm.object_half(ws).gray, gray[:, 232:])


def test_heightmap_input_errors_name_the_argument():
    gray = np.zeros((4, 4), np.uint8)
    with pytest.raises(ValueError, match="height: expected dtype float32, got float64"):
        form2fit.Heightmap(gray, np.zeros((4, 4)))
    with pytest.raises(ValueError, match="gray: expected a 2-D array"):
        form2fit.Heightmap(np.zeros((4, 4, 3), np.uint8), np.zeros((4, 4), np.float32))
    with pytest.raises(ValueError, match="height: is 4 x 5"):
        form2fit.Heightmap(gray, np.zeros((4, 5), np.float32))


def test_heightmap_from_numpy_equals_the_cells_bit_for_bit(observation):
    hm = form2fit.compute_heightmap(*frame_args(observation), sensor=observation["sensor"])
    np.testing.assert_array_equal(hm.height, observation["heightmap_depth"])
    np.testing.assert_array_equal(hm.gray, observation["heightmap_gray"])


def test_the_sensors_projector_fills_its_shadows_from_their_far_end(observation):
    assert observation["sensor"]["baseline_mm"] > 0, "the cell's structured-light sensor has a projector"
    undeclared = form2fit.compute_heightmap(*frame_args(observation))
    by_name = form2fit.compute_heightmap(*frame_args(observation), sensor="structured-light")
    off = form2fit.compute_heightmap(*frame_args(observation), sensor=observation["sensor"], shadow_reach_mm=0)
    np.testing.assert_array_equal(by_name.height, observation["heightmap_depth"])
    np.testing.assert_array_equal(off.height, undeclared.height)
    # The fruits kit's 25 mm walls cast shadows longer than the 3-cell window. A shadow's far end
    # lowers the cells the window gave a wall's height, and gives those it could not fill (0) the
    # floor's.
    changed = by_name.height != undeclared.height
    assert changed.sum() > 20
    was, now = undeclared.height[changed], by_name.height[changed]
    assert ((now < was) | (was == 0)).all()
    with pytest.raises(ValueError, match="sensor: expected None"):
        form2fit.compute_heightmap(*frame_args(observation), sensor=3)


def test_heightmap_from_numpy_equals_the_clis_on_the_same_files(cli, tmp_path, observation):
    form2fit.write_frame(tmp_path / "frame", *frame_args(observation))
    cli("heightmap", "--frame", tmp_path / "frame", "--out", tmp_path / "cli")
    frame = form2fit.read_frame(tmp_path / "frame")
    assert frame["sensor"] is None, "write_frame declares no sensor"
    form2fit.compute_heightmap(frame["depth"], frame["intensity"], frame["intrinsics"], frame["camera_pose"]).write(tmp_path / "py")
    from_cli, from_py = form2fit.Heightmap.read(tmp_path / "cli"), form2fit.Heightmap.read(tmp_path / "py")
    np.testing.assert_array_equal(from_py.height, from_cli.height)
    np.testing.assert_array_equal(from_py.gray, from_cli.gray)


def test_missing_depth_is_missing_not_zero_height(observation):
    depth, intensity, K, X_WC = frame_args(observation)
    # The highest point the camera sees, and a 7 x 7 pixel hole in the depth image around it.
    v, u = np.unravel_index(np.argmin(np.where(depth > 0, depth, np.inf)), depth.shape)
    z = float(depth[v, u])
    p_C = np.array([(u - K[0, 2]) * z / K[0, 0], (v - K[1, 2]) * z / K[1, 1], z, 1.0])
    x, y = (X_WC @ p_C)[:2]
    row, col = (int(c) for c in form2fit.Workspace().cell_of(x, y))
    holed_nan, holed_zero = depth.copy(), depth.copy()
    holed_nan[v - 3:v + 4, u - 3:u + 4] = np.nan
    holed_zero[v - 3:v + 4, u - 3:u + 4] = 0
    with_nan = form2fit.compute_heightmap(holed_nan, intensity, K, X_WC)
    with_zero = form2fit.compute_heightmap(holed_zero, intensity, K, X_WC)
    np.testing.assert_array_equal(with_nan.height, with_zero.height), "NaN and 0 both mean no reading"
    original = observation["heightmap_depth"][row, col]
    assert original > 0.02
    assert with_nan.height[row, col] == pytest.approx(original, abs=0.005), "filled from its neighbours, not read as the table"
    unfilled = form2fit.compute_heightmap(holed_nan, intensity, K, X_WC, fill_radius=0)
    assert unfilled.height[row, col] == 0, "without the fill an unseen cell stays unseen (0)"


def test_frame_input_errors_name_the_argument(observation):
    depth, intensity, K, X_WC = frame_args(observation)
    with pytest.raises(ValueError, match="depth: expected dtype float32"):
        form2fit.compute_heightmap(depth.astype(np.float64), intensity, K, X_WC)
    with pytest.raises(ValueError, match="intrinsics"):
        form2fit.compute_heightmap(depth, intensity, K[:2], X_WC)
    bent = X_WC.copy()
    bent[0, 0] = 2.0
    with pytest.raises(ValueError, match="camera_pose: not a rigid transform"):
        form2fit.compute_heightmap(depth, intensity, K, bent)
    with pytest.raises(ValueError, match="frame"):
        form2fit.compute_heightmap(depth, intensity[:-1], K, X_WC)
    with pytest.raises(ValueError, match="--fill-radius"):
        form2fit.compute_heightmap(depth, intensity, K, X_WC, fill_radius=99)


def test_the_workspace_grid():
    ws = form2fit.Workspace()
    assert (ws.rows, ws.cols, ws.half_cols) == (360, 464, 232)
    assert ws.pixel_size == pytest.approx(0.002)
    x_min, y_min, x_max, y_max = ws.bounds
    assert x_max - x_min == pytest.approx(0.928) and y_max - y_min == pytest.approx(0.72)
    assert ws.cell_of(*ws.cell_center(10, 20)) == pytest.approx((10.5, 20.5))
    coarse = form2fit.Workspace(pixel_size_mm=3)
    assert (coarse.rows, coarse.cols) == (240, 304)
    assert coarse.to_dict()["pixel_size_mm"] == pytest.approx(3)

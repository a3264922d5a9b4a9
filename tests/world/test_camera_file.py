"""The camera JSON: what a render writes reads back as the same camera; bad files are named."""
from __future__ import annotations

import json

import numpy as np
import pytest

from sr_mjx.world.camera import CameraSpec
from sr_mjx.world.camera_file import CameraFileError, camera_record, load_camera_file


def test_camera_record_reads_back_as_the_same_camera(tmp_path):
    cam = CameraSpec(320, 240, 301.5, 299.0, 158.2, 121.7, np.eye(4))
    cam = cam.with_pose(np.array([[0, -1, 0, 0.3], [-0.6, 0, -0.8, 0.1], [0.8, 0, -0.6, 1.4], [0, 0, 0, 1.0]]))
    (tmp_path / "c.json").write_text(json.dumps(camera_record(cam, head_pan_tilt_rad=[0.1, 0.6])))
    back = load_camera_file(tmp_path / "c.json")
    assert (back.width, back.height, back.fx, back.fy, back.cx, back.cy) == (320, 240, 301.5, 299.0, 158.2, 121.7)
    np.testing.assert_allclose(back.pose, cam.pose, atol=1e-6)


@pytest.mark.parametrize("change, field", [({"fx": -5}, "fx"), ({"camera_to_world": [[1, 0, 0]]}, "camera_to_world"),
                                           ({"lens": "wide"}, "lens"), ({"width": 0}, "width")])
def test_bad_camera_files_name_the_field(tmp_path, change, field):
    rec = camera_record(CameraSpec.from_fov(64, 48, 60.0, np.eye(4)))
    rec.update(change)
    (tmp_path / "c.json").write_text(json.dumps(rec))
    with pytest.raises(CameraFileError, match=field):
        load_camera_file(tmp_path / "c.json")


def test_a_rotation_that_is_not_one_is_refused(tmp_path):
    rec = camera_record(CameraSpec.from_fov(64, 48, 60.0, np.eye(4)))
    rec["camera_to_world"][0][0] = 2.0
    (tmp_path / "c.json").write_text(json.dumps(rec))
    with pytest.raises(CameraFileError, match="rotation"):
        load_camera_file(tmp_path / "c.json")


def test_written_camera_files_read_back_for_any_orientation(tmp_path):
    """Rounded as written, 500 random camera orientations still pass the reader's rotation check."""
    from scipy.spatial.transform import Rotation

    path = tmp_path / "camera.json"
    for R in Rotation.random(500, random_state=0).as_matrix():
        pose = np.eye(4)
        pose[:3, :3], pose[:3, 3] = R, [1.2, -0.4, 1.5]
        path.write_text(json.dumps(camera_record(CameraSpec(64, 48, 60.0, 60.0, 31.5, 23.5, pose))))
        assert np.allclose(load_camera_file(path).pose, pose, atol=1e-8)

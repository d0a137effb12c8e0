"""The simulated camera image and the video export (OpenCV)."""

import cv2
import numpy as np

from disasm_gui.core.product.model import Camera, Component, Pose, Product
from disasm_gui.core.servo.render import render_frame, scene_items, write_video


def looking_down(height):
    """A camera pose at (0.5, 0.1, height) looking straight down (camera z = -world z)."""
    m = np.eye(4)
    m[:3, :3] = np.diag([1.0, -1.0, -1.0])
    m[:3, 3] = (0.5, 0.1, height)
    return m


def test_features_are_drawn_where_the_pinhole_puts_them():
    cam = Camera(fx=500, fy=500, cx=160, cy=120, width=320, height=240)
    product = Product(components=[Component("box", pose=Pose((0.5, 0.1, 0.0), (0, 0, 0)))])
    scene = scene_items(product)
    img = render_frame(cam, looking_down(0.5), scene, target="box",
                       features_px=np.array([[100.0, 60.0]]), desired_px=np.array([[250.0, 200.0]]))
    assert img.shape == (240, 320, 3) and img.dtype == np.uint8
    # feature 0 is a filled red disc (BGR (60, 60, 255)) at its pixel
    assert tuple(img[60, 100]) == (60, 60, 255)
    # the desired feature is a green cross
    assert img[200, 250, 1] > 200 and img[200, 250, 2] < 120
    # the target's corner (0.52, 0.12, 0) lies at u = 160 + 500·0.02/0.5 = 180, v = 120 - 20 = 100
    # (camera y = -world y): the outline passes there in the target colour
    patch = img[98:103, 178:183].reshape(-1, 3)
    assert (patch[:, 2] > 200).any()


def test_items_behind_the_camera_are_not_drawn():
    cam = Camera(width=320, height=240, cx=160, cy=120)
    product = Product(components=[Component("box", pose=Pose((0.5, 0.1, 1.0), (0, 0, 0)))])
    with_item = render_frame(cam, looking_down(0.5), scene_items(product))
    without = render_frame(cam, looking_down(0.5), [])
    np.testing.assert_array_equal(with_item, without)


def test_video_round_trip(tmp_path):
    cam = Camera(width=160, height=120, cx=80, cy=60)
    frames = [render_frame(cam, looking_down(0.3 + 0.01 * k), [], features_px=np.array([[10.0 + k, 20.0]]))
              for k in range(12)]
    path = tmp_path / "play.avi"
    assert write_video(frames, path, fps=10) == 12
    cap = cv2.VideoCapture(str(path))
    read = 0
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        assert frame.shape == (120, 160, 3)
        read += 1
    cap.release()
    assert read == 12

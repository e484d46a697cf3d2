"""camera.json: round trip, and a malformed file named with its field."""

import json

import pytest

from recon.errors import ReconError
from recon.inputs.camera_json import read_camera, write_camera
from recon.scene import Camera


def test_round_trip(tmp_path):
    cam = Camera(f=553.25, cx=319.5, cy=241.0, width=640, height=480)
    write_camera(tmp_path / "camera.json", cam, "exif")
    back, source = read_camera(tmp_path / "camera.json")
    assert back == cam and source == "exif"


@pytest.mark.parametrize("field,value,needle", [
    ("f", -3.0, "'f' is -3.0"), ("width", 0, "'width' is 0"), ("cx", "a", "'cx' is 'a'"),
    ("format", "recon-camera/9", "'format'"), ("source", "guess", "'source'")])
def test_bad_field(tmp_path, field, value, needle):
    doc = {"format": "recon-camera/1", "width": 640, "height": 480, "f": 640.0, "cx": 320.0,
           "cy": 240.0, "source": "default"}
    doc[field] = value
    path = tmp_path / "camera.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(ReconError, match=needle) as err:
        read_camera(path)
    assert str(path) in str(err.value)

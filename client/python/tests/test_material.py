"""gonio.Material: text, files, presets, protobuf classes; gonio.colour on known spectra."""

import numpy as np
import pytest

import gonio
from gonio import material_pb2

FILM = """name: "film"
ambient_index: 1.0
layers {
  index: 2.3
  optical_thickness_nm: 310.5
  top { flat {} }
}
backing { kind: BLACK index: 1.0 }
"""


def test_text_round_trip_and_proto_fields():
    m = gonio.Material.from_text(FILM)
    assert m.name == "film"
    again = gonio.Material.from_text(m.to_text())
    assert again.to_bytes() == m.to_bytes()
    p = m.proto
    assert isinstance(p, material_pb2.Material)
    assert p.layers[0].index == 2.3 and p.layers[0].optical_thickness_nm == 310.5
    p.layers[0].optical_thickness_nm = 448.5
    m2 = gonio.Material.from_proto(p)
    assert m2.proto.layers[0].optical_thickness_nm == 448.5
    assert m.proto.layers[0].optical_thickness_nm == 310.5  # a copy, not a view


def test_presets_and_files(tmp_path):
    names = gonio.presets()
    assert "thin-film-310.5" in names and names == sorted(names)
    m = gonio.Material.preset("thin-film-310.5")
    assert m.name == "thin-film-310.5"
    path = tmp_path / "m.textproto"
    path.write_text(gonio.preset_text("glass-pane"))
    assert gonio.Material.from_file(str(path)).name == "glass-pane"
    with pytest.raises(gonio.NotFoundError) as e:
        gonio.Material.preset("no-such-preset")
    assert e.value.code == "NOT_FOUND" and "thin-film-310.5" in e.value.message
    with pytest.raises(gonio.NotFoundError):
        gonio.Material.from_file(str(tmp_path / "missing.textproto"))


def test_validation_names_the_field():
    p = gonio.Material.from_text(FILM).proto
    p.layers[0].index = -2
    with pytest.raises(ValueError, match=r"layers\[0\]\.index"):
        gonio.Material.from_proto(p)


def test_colour_of_known_spectra():
    # A perfect reflector is the white: L* 100, sRGB (1, 1, 1); a flat 0.18 is L* 49.50.
    np.testing.assert_allclose(gonio.colour.lab(np.ones(20)), [100, 0, 0], atol=1e-9)
    # (1e-3: the 20-bin white is D65 integrated over the bins, a hair off the standard white.)
    np.testing.assert_allclose(gonio.colour.srgb(np.ones(20)), [1, 1, 1], atol=1e-3)
    assert gonio.colour.lab(np.full(20, 0.18))[0] == pytest.approx(49.50, abs=0.005)
    # Rows are independent spectra; a red-reflecting spectrum has a hue near 0-60 degrees.
    red = np.where(np.arange(380, 780, 20) + 10 > 600, 0.9, 0.05)
    both = gonio.colour.lab(np.stack([np.ones(20), red]))
    assert both.shape == (2, 3)
    np.testing.assert_array_equal(both[1], gonio.colour.lab(red))
    assert 0 < gonio.colour.hue(red) < 60
    r, g, b = gonio.colour.srgb(red)
    assert r > 0.8 and g < 0.5 and b < 0.5

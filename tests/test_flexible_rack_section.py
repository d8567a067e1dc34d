"""The flexible track's rack beam from the rack system's section, and its geometry tolerance.

References: the idealised UPN 140 channel's figures worked out by hand in
docs/theory/rack_systems.md (A = 2040 mm^2, I = 608.8 cm^4 per channel, axis 31.35 mm below the
pitch line), the Strub bar b h and b h^3 / 12, and the geometry tolerance of
rackdyn.meshes.geometry.
"""

import math

import pytest
from rackdyn.meshes.case import default_case, load_case
from rackdyn.meshes.geometry import geometry_summary, pinion_rack_geometry
from rackdyn.rom.track.flexible import flexible_parameters


def test_ladder_rack_beam_is_the_two_channels():
    p = flexible_parameters(load_case("examples/riggenbach.toml"))
    assert p.rack_area == pytest.approx(2 * 2040e-6, rel=1e-12)
    assert p.rack_I == pytest.approx(2 * 608.8e-8, rel=1e-4)  # hand figure to 4 digits
    assert p.rack_fastener_offset == pytest.approx(0.070, rel=1e-12)  # half of 140 mm
    assert p.rack_contact_height == pytest.approx(31.35e-3, abs=5e-6)  # docs: 31.35 mm
    # cheeks 2 x 2040 mm^2 x 7850 kg/m^3 = 32.0 kg/m, and the rungs on top
    assert 2 * 2040e-6 * 7850 < p.rack_mass < 2.5 * 2 * 2040e-6 * 7850


def test_strub_rack_beam_is_the_bar():
    p = flexible_parameters(default_case())
    assert p.rack_area == pytest.approx(0.060 * 0.060, rel=1e-12)
    assert p.rack_I == pytest.approx(0.060 * 0.060**3 / 12, rel=1e-12)
    assert p.rack_fastener_offset == pytest.approx(0.030, rel=1e-12)


def test_abt_rack_beam_carries_both_lamellae():
    p = flexible_parameters(load_case("examples/abt_two_lamellae.toml"))
    assert p.rack_area == pytest.approx(0.050 * 0.145, rel=1e-12)  # 2 x 25 mm x 145 mm


def test_geometry_prints_the_ladder_not_a_base():
    text = geometry_summary(pinion_rack_geometry(load_case("examples/riggenbach.toml")))
    rack = [line for line in text.splitlines() if line.strip().startswith("rack:")][0]
    assert "ladder" in rack and "base" not in rack
    assert "base 60.0 mm" in geometry_summary(pinion_rack_geometry(default_case()))


def test_flexible_track_uses_the_geometry_tolerance():
    """A 120 mm rack written as module 38.197 (25 teeth end 2999.99 mm, 9.6 um short of the
    support at 3 m) runs; 0.2 mm off is refused, naming the tolerance."""
    ok = default_case().replace_sections({
        "gear": {"module": 38.197e-3}, "rack": {"teeth": 25}, "supports": {"count": 6}})
    assert abs(25 * math.pi * 38.197e-3 - 3.0) < 1e-4
    flexible_parameters(ok)
    off = default_case().replace("gear", module=100.0083e-3 / math.pi)  # 24 teeth: 2400.2 mm
    with pytest.raises(ValueError, match=r"ends 0\.199.* mm from a support.*within 0\.1 mm, "
                                         "the geometry tolerance"):
        flexible_parameters(off)

"""Lamps and metal: a spot's hot spot and fall-off, a polished bar's highlight moving with the head, the
arms' shadows on the bars, and today's scene untouched when nothing is set."""

import math

import mujoco
import numpy as np
import pytest

from nao_guide.core import nao_model as nm
from nao_guide.core.frames import apply
from nao_guide.core.instrument import load_instrument
from nao_guide.robot.sim import scene
from nao_guide.robot.sim import textures as tex
from nao_guide.robot.sim.aim import aim
from nao_guide.robot.sim.scenario import (
    LAB_LIGHTING,
    Lighting,
    default_scenario,
    resolve_lighting,
    scenario_from_text,
    with_overrides,
)
from nao_guide.robot.sim.world import Simulation

QUIET = with_overrides(default_scenario("twin"), camera__noise=0.0, camera__blur=0.0, scene__count=0)


def _sim(**lighting: object) -> Simulation:
    return Simulation(with_overrides(QUIET, **{f"lighting__{k}": v for k, v in lighting.items()}))


def _grey(img: np.ndarray) -> np.ndarray:
    return img.astype(float).mean(axis=2)


def test_default_scene_is_todays_and_lab_values_parse():
    inst = load_instrument(None)
    grips = {s: QUIET.beaters[s] for s in nm.SIDES}
    xml, assets = scene.build_mjcf(inst, grips, 0.0, [], 0)
    assert "numquads" not in xml and "priority" not in xml and 'type="spot"' not in xml
    assert xml.count('solref="0.004 0.6" solimp="0.9 0.97') == len(inst.bars)
    assert xml.count('specular="0.6" shininess="0.6"') == len(inst.bars)
    again, assets2 = scene.build_mjcf(inst, grips, 0.0, [], 0, lighting=Lighting(), contacts=None)
    assert again == xml and assets2 == assets
    bar = inst.bars[0]
    assert np.array_equal(tex.bar_top(bar, 10, scene.NODE_FRACTION), tex.bar_top(bar, 10, scene.NODE_FRACTION, 0.06))
    # The default lights keep MuJoCo's own values for what today's world never set.
    compiled = mujoco.MjModel.from_xml_string(xml, assets)
    s = Simulation(QUIET)
    for name in ("light_type", "light_pos", "light_attenuation", "light_cutoff", "light_exponent"):
        np.testing.assert_array_equal(getattr(s.model, name), getattr(compiled, name), err_msg=name)
    s.close()
    lab = scenario_from_text("[lighting]\n" + "\n".join(
        f"{k} = {v!r}".replace("(", "[").replace(")", "]").replace("'", '"') for k, v in LAB_LIGHTING.items()))
    assert lab.lighting.lamp == "spot" and lab.lighting.bar_finish == "anodised"
    assert resolve_lighting(lab.lighting).lights[0].spot


@pytest.mark.parametrize("text, key", [
    ('[lighting]\nlamp = "torch"', "lamp"),
    ('[lighting]\nspot_cutoff_deg = 120', "spot_cutoff_deg"),
    ('[lighting]\nattenuation = [0, 0, 0]', "attenuation"),
    ('[lighting]\nbar_finish = "chrome"', "bar_finish"),
    ('[contacts]\ntimeconst_ms = 0.2', "timeconst_ms"),
])
def test_bad_lamp_and_contact_values_name_the_key(text, key):
    with pytest.raises(Exception, match=key):
        scenario_from_text(text, "bad.toml")


def _table_relative_to_a_far_lamp(**lamp: object) -> np.ndarray:
    """The robot's view of the table beyond the instrument under `lamp`, divided by the same view under
    the far (directional) lamp: the wood's texture cancels out, the lamp's pattern stays."""
    images = []
    for kw in ({}, lamp):
        s = _sim(**kw)
        images.append(_grey(s.render_clean()))
        s.close()
    return (images[1] / np.maximum(images[0], 1.0))[20:180]  # rows: far end (top) to near the instrument


def test_a_spot_lamp_has_a_hot_spot_and_its_light_falls_off_with_distance():
    spot = _table_relative_to_a_far_lamp(lamp="spot", lamp_height_m=0.8, spot_cutoff_deg=45.0, spot_exponent=20.0)
    w = spot.shape[1]
    middle = slice(w // 2 - 40, w // 2 + 40)
    centre, sides = spot[:, middle].mean(), np.r_[spot[:, :60].ravel(), spot[:, -60:].ravel()].mean()
    assert centre > 1.3 * sides, (centre, sides)
    assert spot[-30:, middle].mean() > 1.2 * spot[:30, middle].mean()
    # A low bulb: the inverse square darkens the far end of the table more than no fall-off does.
    bulb = _table_relative_to_a_far_lamp(lamp="point", lamp_height_m=0.3, attenuation=(0.0, 0.0, 1.0))
    even = _table_relative_to_a_far_lamp(lamp="point", lamp_height_m=0.3, attenuation=(1.0, 0.0, 0.0))
    falloff = [b[-30:, middle].mean() / b[:30, middle].mean() for b in (bulb, even)]
    assert falloff[0] > 1.15 * falloff[1], falloff


def _specular_world_centroid(s: Simulation) -> tuple[np.ndarray, float]:
    """Where on the bars' plane the key lamp's highlight is (torso frame), and its peak in grey levels."""
    full = _grey(s.render_clean())
    keep = s.model.light_specular[0].copy()
    s.model.light_specular[0] = 0.0
    diffuse_only = _grey(s.render_clean())
    s.model.light_specular[0] = keep
    spec = np.clip(full - diffuse_only, 0.0, None)
    spec[spec < 0.5 * spec.max()] = 0.0
    v, u = np.nonzero(spec)
    wts = spec[v, u]
    uc, vc = float((u * wts).sum() / wts.sum()), float((v * wts).sum() / wts.sum())
    fx = (nm.IMAGE_WIDTH / 2) / math.tan(nm.CAMERA_HFOV / 2)
    fy = (nm.IMAGE_HEIGHT / 2) / math.tan(nm.CAMERA_VFOV / 2)
    T = s.true_camera_pose()
    ray = T[:3, :3] @ np.array([(uc + 0.5 - nm.IMAGE_WIDTH / 2) / fx, (vc + 0.5 - nm.IMAGE_HEIGHT / 2) / fy, 1.0])
    plane_z = s.true_instrument_pose()[2, 3]
    k = (plane_z - T[2, 3]) / ray[2]
    return T[:3, 3] + k * ray, float(np.clip(full - diffuse_only, 0.0, None).max())


def test_a_polished_bars_highlight_glares_and_moves_when_the_head_turns():
    """A spot in front of the robot (the north preset) mirrors in the bars: on polished bars the glare is
    strong, and it slides along the instrument as the head (so the camera) turns."""
    s = _sim(preset="north", lamp="spot", bar_finish="polished")
    matte = _sim(preset="north", lamp="spot")
    spots, peaks = [], []
    for yaw in (-0.25, 0.25):
        s.set_true_joint_angles(["HeadYaw"], np.array([yaw]))
        matte.set_true_joint_angles(["HeadYaw"], np.array([yaw]))
        p, peak = _specular_world_centroid(s)
        spots.append(p)
        peaks.append((peak, _specular_world_centroid(matte)[1]))
    s.close()
    matte.close()
    for shiny, dull in peaks:
        assert shiny > 60.0 and shiny > 1.6 * dull, peaks
    moved = np.linalg.norm(spots[0][:2] - spots[1][:2])
    assert moved > 0.005, spots


def _arms_over_the_bars(s: Simulation) -> None:
    T = s.true_instrument_pose()
    for side, bar in ((nm.Side.LEFT, 3), (nm.Side.RIGHT, 9)):
        point = s.instrument.hover_point(bar) + np.array([0.0, 0.0, 0.02])
        s.set_true_joint_angles(nm.arm_joint_names(side), aim(s, side, apply(T, point)))


@pytest.mark.parametrize("lamp", ["directional", "spot"])
def test_the_arms_shadows_darken_the_bars_under_them(lamp):
    """Arms at rest, then beaters held just above two bars: where the arms themselves are not in view
    (found in renders without shadows), the bars under them get darker, and only with shadows on."""
    s = _sim(lamp=lamp)
    views = {}
    for pose in ("rest", "over"):
        if pose == "over":
            _arms_over_the_bars(s)
        for shadows in (1, 0):
            s.model.light_castshadow[0] = shadows
            views[pose, shadows] = _grey(s.render_clean())[240:420]  # the instrument's rows
    s.close()
    arm_in_view = np.abs(views["over", 0] - views["rest", 0]) > 3
    darker = (views["rest", 1] - views["over", 1])[~arm_in_view]
    assert (darker > 25).mean() > 0.02, (darker > 25).mean()

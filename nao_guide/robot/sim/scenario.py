"""Scenario files: one simulated world to run the product in (DESIGN.md section 6).

A scenario says where the instrument stands (or that a simulated visitor places it), how the room is lit,
how imprecise the robot's motors are, how the beaters sit in its hands, how noisy its camera is and how
much clutter lies around. Benchmarks and tests are built from scenarios; anyone can write one and run it
with `--scenario FILE`. An empty file is valid: every value has a default.

Values keep the units people write in the file (the unit is in the field name: `yaw_deg`, `along_mm`);
properties without a unit suffix (`Placement.yaw`, `Grip.along`, `Imprecision.backlash`, ...) give SI
units (metres, radians) for code.

The sections live in their own modules (lighting.py, imprecision.py, scenario_parts.py); this one puts them
together, reads scenario files, and is where callers import all of them from.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from nao_guide.core.nao_model import JOINTS, SIDES, Side
from nao_guide.core.tomlfile import (
    FileProblem,
    TomlDoc,
    get_bool,
    get_choice,
    get_int,
    get_number,
    get_text,
    get_vector,
)
from nao_guide.robot.sim.body import parse_body
from nao_guide.robot.sim.camera_settings import CAMERA_SWITCHES, LAB_CAMERA
from nao_guide.robot.sim.contacts import CONTACT_RANGES, IMPEDANCE_MAX, IMPEDANCE_MIN, LAB_CONTACTS, Contacts
from nao_guide.robot.sim.imprecision import (
    ARM_JOINT_NAMES,
    IMPRECISION_RANGES,
    OFFSET_LIMIT_DEG,
    PROFILE_BACKLASH_DEG,
    PROFILE_NOISE_DEG,
    PROFILE_OFFSETS_DEG,
    PROFILES,
    RANDOM_OFFSET_LIMIT_DEG,
    Imprecision,
    resolve_offsets,
)
from nao_guide.robot.sim.lighting import (
    ATTENUATION,
    ATTENUATION_LIMIT,
    BAR_FINISHES,
    DIRECTION_LIMIT,
    LAB_LIGHTING,
    LAMP_COLOUR,
    LAMP_KINDS,
    LIGHT_PRESETS,
    LIGHT_PRESETS_TABLE,
    LIGHTING_RANGES,
    MAX_LIGHTS,
    Lighting,
    LightPreset,
    LightSetup,
    LightSpec,
    attenuation_problem,
    direction_problem,
    resolve_lighting,
)
from nao_guide.robot.sim.ranges import Range
from nao_guide.robot.sim.realism import DEFAULT_REALISM, REALISMS, Realism, fragment, merged
from nao_guide.robot.sim.scenario_parts import (
    CAMERA_RANGES,
    CLUTTER_MAX,
    DISTORTIONS,
    GRIP_RANGES,
    PLACEMENT_MODES,
    PLACEMENT_RANGES,
    Beaters,
    CameraEffects,
    Clutter,
    Grip,
    Placement,
)
from nao_guide.robot.sim.sound.settings import SAMPLE_RATES_HZ, SOUND_MODELS, SOUND_PROGRAMS, SOUND_RANGES, Sound

SEED_MAX = 2**32 - 1


# --- the scenario --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Scenario:
    name: str = "default"
    seed: int = 0
    description: str = ""
    instrument: Placement = field(default_factory=Placement)
    lighting: Lighting = field(default_factory=Lighting)
    robot: Imprecision = field(default_factory=Imprecision)
    beaters: Beaters = field(default_factory=Beaters)
    camera: CameraEffects = field(default_factory=CameraEffects)
    scene: Clutter = field(default_factory=Clutter)
    sound: Sound = field(default_factory=Sound)
    contacts: Contacts = field(default_factory=Contacts)
    realism: Realism = "twin"
    """Which set of effects the world started from; a Scenario built in code without one is the twin (the
    dataclasses' defaults), a file that does not say is the lab."""
    source: Path | None = None
    """The file it was read from (None: built in code)."""

    @property
    def clutter_seed(self) -> int:
        return self.seed if self.scene.seed is None else self.scene.seed

    @property
    def joint_offsets(self) -> dict[str, float]:
        """resolve_offsets for this scenario's robot and seed, radians."""
        return resolve_offsets(self.robot, self.seed)

    @property
    def light_setup(self) -> LightSetup:
        return resolve_lighting(self.lighting)


def default_scenario(realism: Realism = DEFAULT_REALISM) -> Scenario:
    """The world with nothing else set (instrument well placed, overhead light) and `realism`'s effects
    (robot/sim/realism.py), as a file saying only `realism = "..."` would give: the lab unless told."""
    return scenario_from_text(f'realism = "{realism}"', name="default")


def with_overrides(scenario: Scenario, **changes: Any) -> Scenario:
    """A copy with fields replaced; `section__field=value` replaces one field of a section, e.g.
    `with_overrides(s, seed=3, lighting__preset="dark", beaters__left=Grip(along_mm=10))`."""
    top: dict[str, Any] = {}
    nested: dict[str, dict[str, Any]] = {}
    for key, value in changes.items():
        section, sep, name = key.partition("__")
        if sep:
            nested.setdefault(section, {})[name] = value
        else:
            top[key] = value
    for section, values in nested.items():
        top[section] = replace(top.get(section, getattr(scenario, section)), **values)
    return replace(scenario, **top)


# --- reading files -----------------------------------------------------------------------------------
_TOP_KEYS = ("name", "seed", "description", "realism", "instrument", "lighting", "robot", "beaters", "camera", "scene",
             "sound", "contacts")
_PLACEMENT_KEYS = ("mode", "x", "y", "height", "yaw_deg", "file")
_LIGHTING_KEYS = ("preset", "direction", "intensity", "colour", "ambient", "daylight", "lamp", "lamp_height_m",
                  "attenuation", "spot_cutoff_deg", "spot_exponent", "bar_finish")
_ROBOT_KEYS = ("profile", "offsets_deg", "backlash_deg", "noise_deg", "body")
_BEATER_KEYS = ("left", "right", "in_hands")
_GRIP_KEYS = tuple(GRIP_RANGES)
_CAMERA_KEYS = ("distortion", *CAMERA_SWITCHES, *CAMERA_RANGES)
_SCENE_KEYS = ("count", "seed")
_SOUND_KEYS = ("model", "program", "soundfont_file", "sample_rate_hz", *SOUND_RANGES)


def load_scenario(path: Path | str) -> Scenario:
    """Read a scenario file; any mistake raises FileProblem naming the file, line, key and fix."""
    return _parse(TomlDoc(path), Path(path))


def scenario_from_text(text: str, name: str = "<string>") -> Scenario:
    """Parse scenario text; `name` stands for the file in messages and as the folder for `file`."""
    return _parse(TomlDoc(name, text), None)


def _defaults(cls: type) -> dict[str, Any]:
    return {f.name: f.default for f in fields(cls)}


def _numbers(doc: TomlDoc, table: str, node: dict[str, Any], cls: type,
             ranges: Mapping[str, Range]) -> dict[str, Any]:
    """Every ranged number of one section; a key left out keeps the dataclass default (maybe None)."""
    defaults = _defaults(cls)
    out: dict[str, Any] = {}
    for key, (lo, hi, unit) in ranges.items():
        if key in node or defaults[key] is not None:
            out[key] = get_number(doc, table, node, key, defaults[key], lo, hi, unit)
    return out


def _parse(doc: TomlDoc, source: Path | None) -> Scenario:
    top = doc.table("", _TOP_KEYS)
    realism: Realism = get_choice(doc, "", top, "realism", DEFAULT_REALISM, REALISMS)  # type: ignore[assignment]
    doc.data = merged(doc.data, fragment(realism))  # the file's own keys win
    seed = get_int(doc, "", top, "seed", 0, 0, SEED_MAX)
    return Scenario(
        name=get_text(doc, "", top, "name", doc.path.stem),
        seed=seed,
        description=get_text(doc, "", top, "description", ""),
        instrument=_placement(doc),
        lighting=_lighting(doc),
        robot=_imprecision(doc),
        beaters=Beaters(**{side.value: _grip(doc, side) for side in SIDES},
                        in_hands=get_bool(doc, "beaters", doc.table("beaters", _BEATER_KEYS), "in_hands", True)),
        camera=_camera(doc),
        scene=_clutter(doc),
        sound=_sound(doc),
        contacts=_contacts(doc),
        realism=realism,
        source=source,
    )


def _placement(doc: TomlDoc) -> Placement:
    node = doc.table("instrument", _PLACEMENT_KEYS)
    file = None
    if "file" in node:
        name = get_text(doc, "instrument", node, "file", "")
        file = doc.path.parent / name
        if not file.is_file():
            raise doc.problem("instrument", "file", f"no instrument file {file}",
                              "give a path relative to this scenario file, or leave 'file' out")
    return Placement(
        mode=get_choice(doc, "instrument", node, "mode", Placement.mode, PLACEMENT_MODES),
        file=file,
        **_numbers(doc, "instrument", node, Placement, PLACEMENT_RANGES),
    )


def _lighting(doc: TomlDoc) -> Lighting:
    node = doc.table("lighting", _LIGHTING_KEYS)
    preset = get_choice(doc, "lighting", node, "preset", Lighting.preset, LIGHT_PRESETS)
    direction = colour = None
    if "direction" in node:
        d = get_vector(doc, "lighting", node, "direction", (0.0, 0.0, -1.0), 3, -DIRECTION_LIMIT,
                       DIRECTION_LIMIT)
        reason = direction_problem((d[0], d[1], d[2]))
        if reason:
            raise doc.problem("lighting", "direction", f"{list(d)} {reason}",
                              "e.g. [0, 0, -1] shines straight down, [-1, 0, -1] from the north")
        direction = (d[0], d[1], d[2])
    if "colour" in node:
        c = get_vector(doc, "lighting", node, "colour", LAMP_COLOUR, 3, 0.0, 1.0)
        colour = (c[0], c[1], c[2])
    attenuation = None
    if "attenuation" in node:
        a = get_vector(doc, "lighting", node, "attenuation", ATTENUATION, 3, 0.0, ATTENUATION_LIMIT)
        attenuation = (a[0], a[1], a[2])
        reason = attenuation_problem(attenuation)
        if reason:
            raise doc.problem("lighting", "attenuation", f"{list(a)} {reason}",
                              "e.g. [0, 0, 1]: the inverse square of the distance, as a bulb's light")
    return Lighting(preset=preset, direction=direction, colour=colour, attenuation=attenuation,
                    lamp=get_choice(doc, "lighting", node, "lamp", Lighting.lamp, LAMP_KINDS),  # type: ignore[arg-type]
                    bar_finish=get_choice(doc, "lighting", node, "bar_finish", Lighting.bar_finish,  # type: ignore[arg-type]
                                          BAR_FINISHES),
                    **_numbers(doc, "lighting", node, Lighting, LIGHTING_RANGES))


def _imprecision(doc: TomlDoc) -> Imprecision:
    node = doc.table("robot", _ROBOT_KEYS)
    joints = tuple(JOINTS)
    offsets_node = node.get("offsets_deg", {})
    if not isinstance(offsets_node, dict):
        raise doc.problem("robot", "offsets_deg", f"must be a table of joint = degrees, not {offsets_node!r}",
                          "write [robot.offsets_deg] and below it lines like LShoulderPitch = 1.5")
    offsets: dict[str, float] = {}
    for name in offsets_node:
        if name not in JOINTS:
            raise doc.problem("robot.offsets_deg", name, "is not a NAO arm or head joint",
                              f"use one of: {', '.join(joints)}")
        offsets[name] = get_number(doc, "robot.offsets_deg", offsets_node, name, None,
                                   -OFFSET_LIMIT_DEG, OFFSET_LIMIT_DEG, "degrees")
    return Imprecision(
        profile=get_choice(doc, "robot", node, "profile", Imprecision.profile, PROFILES),
        offsets_deg=offsets,
        body=parse_body(doc),
        **_numbers(doc, "robot", node, Imprecision, IMPRECISION_RANGES),
    )


def _grip(doc: TomlDoc, side: Side) -> Grip:
    doc.table("beaters", _BEATER_KEYS)
    table = f"beaters.{side.value}"
    node = doc.table(table, _GRIP_KEYS)
    return Grip(**_numbers(doc, table, node, Grip, GRIP_RANGES))


def _camera(doc: TomlDoc) -> CameraEffects:
    node = doc.table("camera", _CAMERA_KEYS)
    defaults = _defaults(CameraEffects)
    return CameraEffects(
        distortion=get_choice(doc, "camera", node, "distortion", CameraEffects.distortion, DISTORTIONS),
        **{key: get_bool(doc, "camera", node, key, defaults[key]) for key in CAMERA_SWITCHES},
        **_numbers(doc, "camera", node, CameraEffects, CAMERA_RANGES),
    )


def _contacts(doc: TomlDoc) -> Contacts:
    node = doc.table("contacts", tuple(CONTACT_RANGES))
    contacts = _numbers(doc, "contacts", node, Contacts, CONTACT_RANGES)
    lo, hi = contacts.get("impedance_min", IMPEDANCE_MIN), contacts.get("impedance_max", IMPEDANCE_MAX)
    if lo > hi:
        key = "impedance_min" if "impedance_min" in node else "impedance_max"
        raise doc.problem("contacts", key, f"impedance_min {lo:g} is above impedance_max {hi:g}",
                          "the impedance rises from impedance_min to impedance_max")
    return Contacts(**contacts)


def _clutter(doc: TomlDoc) -> Clutter:
    node = doc.table("scene", _SCENE_KEYS)
    seed = get_int(doc, "scene", node, "seed", 0, 0, SEED_MAX) if "seed" in node else None
    return Clutter(count=get_int(doc, "scene", node, "count", Clutter.count, 0, CLUTTER_MAX), seed=seed)


def _sound(doc: TomlDoc) -> Sound:
    node = doc.table("sound", _SOUND_KEYS)
    rate = get_int(doc, "sound", node, "sample_rate_hz", Sound.sample_rate_hz, min(SAMPLE_RATES_HZ),
                   max(SAMPLE_RATES_HZ))
    if rate not in SAMPLE_RATES_HZ:
        raise doc.problem("sound", "sample_rate_hz", f"{rate} is not a rate the microphone delivers",
                          f"use one of: {', '.join(map(str, SAMPLE_RATES_HZ))}")
    extra: dict[str, Any] = {}
    if "soundfont_file" in node:  # absolute, or relative to the scenario file
        extra["soundfont_file"] = doc.path.parent / get_text(doc, "sound", node, "soundfont_file", "")
    return Sound(
        model=get_choice(doc, "sound", node, "model", Sound.model, SOUND_MODELS),  # type: ignore[arg-type]
        program=get_choice(doc, "sound", node, "program", Sound.program, SOUND_PROGRAMS),  # type: ignore[arg-type]
        sample_rate_hz=rate,
        **extra,
        **_numbers(doc, "sound", node, Sound, SOUND_RANGES),
    )


__all__ = [  # the sections live in their own modules (lighting, imprecision, body, camera_settings, contacts,
    # sound, scenario_parts); callers import them here
    "ARM_JOINT_NAMES", "BAR_FINISHES", "CAMERA_RANGES", "CAMERA_SWITCHES", "CLUTTER_MAX", "CONTACT_RANGES",
    "DIRECTION_LIMIT", "DISTORTIONS", "GRIP_RANGES", "IMPRECISION_RANGES", "LAB_CAMERA", "LAB_CONTACTS",
    "LAB_LIGHTING", "LAMP_COLOUR", "LAMP_KINDS", "LIGHTING_RANGES", "LIGHT_PRESETS", "LIGHT_PRESETS_TABLE",
    "MAX_LIGHTS", "OFFSET_LIMIT_DEG", "PLACEMENT_MODES", "PLACEMENT_RANGES", "PROFILES", "PROFILE_BACKLASH_DEG",
    "PROFILE_NOISE_DEG", "PROFILE_OFFSETS_DEG", "RANDOM_OFFSET_LIMIT_DEG", "SEED_MAX", "Beaters", "CameraEffects",
    "Clutter", "Contacts", "FileProblem", "Grip", "Imprecision", "LightPreset", "LightSetup", "LightSpec",
    "Lighting", "Placement", "Range", "Scenario", "Sound", "default_scenario", "load_scenario",
    "resolve_lighting", "resolve_offsets", "scenario_from_text", "with_overrides",
]

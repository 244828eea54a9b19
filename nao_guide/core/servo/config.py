"""How the servo looks, corrects and decides: its configuration and its modes (shared by every servo module)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

ServoPhase = Literal["servo", "survey"]
""""servo": closing the error above the E bars; "survey": one look at another bar."""


@dataclass(frozen=True)
class ServoConfig:
    """How the servo looks, corrects and decides. Lengths in metres, angles in radians, image sizes in pixels."""

    tolerance_px: float = 6.0
    """Converged at the servo point when the head is seen within this (u and v) of its wanted place: about
    2.5 mm, two and a half times the scatter of the head from one move to the next (backlash and noise: a
    tighter threshold would only wait for a lucky move; what is learnt is kept either way)..."""
    tolerance_rho_px: float = 1.0
    """... and its apparent radius within this (about 6 mm in depth: the survey pins the depth down)."""
    max_iterations: int = 8
    """Looks at the servo point before giving up on an arm."""
    max_misses: int = 3
    """An arm seen before and then missed in one look fewer than this in a row over its servo point is left
    with what was learnt (a dark bar in dim light); the survey adds to it."""
    retry_height: float = 0.008
    """After a look that did not find a head it had seen, look again this much higher per miss (another
    background behind the ball)."""
    approach_height: float = 0.030
    """The first look is from this much above the servo point: an uncorrected head can be off by as much
    (a beater turned in the hand), and must not land on the bars."""
    unseen_looks: int = 4
    """Looks at the servo point that do not find a head not seen yet before it is reported not seen: the
    first two from `approach_height` (the second with the head turned toward the arm: a beater held far
    out), then ..."""
    unseen_retry_height: float = 0.025
    """... each this much higher than the one before: a head low over the bars sits on its own shadow under
    a lamp (bench play lab trial 3, dark: a quarter of its edge clear at 5 mm over the bar), and higher up
    the shadow falls away from it. (Higher from the second look on, trial 10's head, held 22 mm out, rose
    out of the view instead.)"""
    survey: int = 3
    """Further bars each arm is looked at once, spread over the bars it plays (farthest from those already
    seen first), so the correction is measured across its reach rather than extrapolated from one point."""
    beyond_middle: int = 0
    """Bars of the other half each arm may play (and is surveyed over). None by default: an arm reaching
    past the middle swings its stick low over the other half's bars (measured: it touched a second bar),
    and with each arm on its own half every shipped song still plays at its written tempo."""
    survey_height: float = 0.010
    """Survey looks are from this much above the hover point (ShoulderPitch turned, as the first look): the
    estimate has not seen the arm at those bars yet (off there by up to 5 mm), and a head moved low between
    bars it has not been seen over brushed them (bench play lab trial 5: 27 stray contacts in the survey's
    moves at the hover height). What the look sees belongs to the posture it was taken in either way."""
    survey_retry_height: float = 0.025
    """A survey bar whose look did not find the head is looked at once more, this much higher (m): in dim
    light a head low over the bars sits on its own shadow (bench play lab trial 3, worn, dark, seed 0: the
    left arm seen over none of its three survey bars, a third of its edge clear; its estimate 8 mm off in
    height over the bars it was not seen at)."""
    survey_margin_px: float = 24.0
    """A survey bar is looked at with the head straight only if the head, hovering there, is this far
    inside the image all round (about 10 mm: an uncorrected head is off by as much, and a head cut by the
    image's border is seen biased); otherwise with the head turned toward its arm, if it is inside then."""
    pixel_sigma: float = 0.25
    """Noise of a head's centre in the image (px, one axis)."""
    rho_sigma: float = 0.45
    """Noise of its apparent radius (px)."""
    motor_sigma: float = 0.0018
    """How far the head lands from one move to the next for the same command (m, per axis): the joints'
    backlash and noise, which no correction removes. Measured in the lab world on a worn robot (backlash
    1.2°, noise 0.4° a move): the head of one command lands 2.1-2.4 mm apart (median, in space) from one
    move to the next, and up to 6 mm apart approached from either side. (0.8 mm, a v5's scatter, made the fit
    trust single looks of a worn arm and chase their scatter: joint offsets of -10° for true ones of 4°.)"""
    camera_sigma: float = math.radians(0.3)
    """How far the camera turns from where the head's encoders say from one look to the next (rad): the head
    joints' own scatter; it moves the whole image, by f times this (about 3 px)."""
    carried_inflation: float = 4.0
    """A look carried over from an earlier servo has its covariance multiplied by this per servo (its weight
    halves in standard deviation): it still fixes what the new looks leave open ..."""
    max_carried: int = 2
    """... and is dropped after this many servos."""
    joint_prior: float = math.radians(3.0)
    """Expected size of a joint's calibration offset (rad, one sigma)."""
    head_prior: float = 0.025
    """Expected size of the head's offset in the hand (m, one sigma): a beater held 2.5 cm off."""
    gauss_newton_steps: int = 6
    """Gauss-Newton iterations of a fit at most (it stops sooner once a step is negligible)."""
    regrip_offset: float = 0.080
    """A head this far (m) from where the model puts it means the beater is held wrong: ask again. A worn
    robot's calibration (±4° a joint) moves it by up to about 30 mm; a beater slid 25 mm along the stick,
    turned and tilted by 10° adds up to about 50 mm (the 160 mm stick swings its head 28 mm for each 10°).
    At 50 mm a worn robot holding its beater within those limits was asked to regrip it ..."""
    regrip_along: float = 0.050
    """... and a head this far (m) along the stick from where the model puts it is a beater slid too far in
    or out: 25 mm of grip and what a worn robot's calibration adds along the stick come to 44.7 mm at the
    corner of those limits (tests/test_servo.py), and the fit is good to a millimetre or two there."""
    slip_distance: float = 0.008
    """A head seen this far from where the estimate puts it (while hovering) has slipped in the hand."""
    search_radius: float = 0.035
    """How far from the prediction the detector looks for a head on the first look (uncorrected)..."""
    search_yaw: float = 0.3
    """After a first look that missed a head, the head turns this much (rad) toward that arm: a beater held
    far out can put its head beyond the image's edge."""
    refined_search_radius: float = 0.015
    """... and once the arm has been seen (the prediction is then good to a few millimetres)."""
    gate: float = 5.0
    """A head seen farther than this many standard deviations from where the estimate expects it (image
    noise, the motors' scatter and the estimate's own uncertainty) is not trusted for the fit."""

    def __post_init__(self) -> None:
        if self.max_iterations < 1:
            raise ValueError("max_iterations must be at least 1")


DEFAULT_SERVO = ServoConfig()

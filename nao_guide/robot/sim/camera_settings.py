"""The [camera] section of a scenario: what the simulated bottom camera does to a clean rendering, and when
its frames arrive.

Every effect beyond the original four (noise, blur, exposure, distortion) is off by default, so the default
world renders byte for byte as before; `LAB_CAMERA` holds the values a real NAO's camera has (issue 12).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from nao_guide.core.nao_model import CAMERA_FPS, THESIS_CALIBRATIONS, CameraCalibration
from nao_guide.robot.sim.ranges import Range, check_choice, check_ranges

DISTORTIONS = ("none", "v5", "v6")
CAMERA_RANGES: dict[str, Range] = {
    "noise": (0.0, 30.0, "grey levels"),
    "blur": (0.0, 5.0, "px"),
    "exposure": (0.2, 3.0, ""),
    "exposure_target": (30.0, 220.0, "grey levels"),
    "exposure_step": (0.05, 1.0, ""),
    "white_balance_step": (0.05, 1.0, ""),
    "exposure_ms": (0.0, 33.0, "ms"),
    "readout_ms": (0.0, 60.0, "ms"),
    "shot_noise": (0.0, 10.0, "grey levels"),
    "read_noise": (0.0, 10.0, "grey levels"),
    "vignetting": (0.0, 0.8, ""),
    "tone_gamma": (1.5, 3.0, ""),
    "focal_error_pct": (0.0, 10.0, "%"),
    "principal_error_px": (0.0, 30.0, "px"),
    "fps": (2.5, 30.0, "frames/s"),
    "latency_ms": (0.0, 200.0, "ms"),
    "latency_jitter_ms": (0.0, 200.0, "ms"),
    "drop_rate": (0.0, 0.5, ""),
}
"""Every number of [camera]: (lowest, highest, unit)."""
DISPLAY_GAMMA = 2.2
"""The rendering's colours were chosen on a display that decodes with this gamma (sRGB's, about)."""
CAMERA_SWITCHES = ("yuv422", "auto_exposure", "auto_white_balance", "motion_blur")
"""The on/off keys of [camera]."""

# --- what a real NAO's camera has ----------------------------------------------------------------------
LAB_YUV422 = True
"""ALVideoDevice.getImageRemote delivers kYUV422 (NAOqi's native colour space): full-resolution luma, one
chroma pair per two horizontal pixels."""
LAB_AUTO_EXPOSURE = True
LAB_AUTO_WHITE_BALANCE = True
"""NAO's camera runs with AEC/AGC and AWB on (ALVideoDevice kCameraAutoExpositionID, kCameraAutoWhiteBalanceID
are 1 by default)."""
LAB_EXPOSURE_TARGET = 112.0
"""OV5640 (NAO V5/V6 camera) default AEC stable range 0x68..0x78 (104..120 grey levels): its middle."""
LAB_EXPOSURE_STEP = 0.3
LAB_WHITE_BALANCE_STEP = 0.15
"""Per-frame fraction of the remaining (log) error corrected: the AE settles in about ten frames (a third of a
second at 30 fps), AWB about twice as slowly, as a sensor's loops do after a lamp is switched."""
LAB_EXPOSURE_MS = 10.0
"""Exposure time at which the clean rendering has its brightness: 1/100 s, the flicker-free exposure under
50 Hz mains light (a lab in the Netherlands); the AE lengthens it in the dark up to the frame period."""
LAB_MOTION_BLUR = True
LAB_READOUT_MS = 28.0
"""Rolling shutter: the OV5640 reads its 480 VGA rows in about 28 ms of the 33 ms frame at 30 fps."""
LAB_SHOT_NOISE = 2.2
"""Photon noise at mid grey and unit gain: a 1.4 um OV5640 pixel holds about 5000 e-, so 128 grey levels
are ~2500 e-, sqrt of which is 50 e- = 2.2 grey levels (physics)."""
LAB_READ_NOISE = 0.8
"""Read noise at unit gain, grey levels: a few e- of the pixel plus ADC and fixed-pattern noise of a
consumer CMOS sensor; it is multiplied by the gain the AE adds in the dark."""
LAB_VIGNETTING = 0.25
"""Brightness lost in the image corners: cos^4 of NAO's 34 degree half-diagonal field would be 52 %; the
ISP's lens-shading correction leaves about a quarter (an estimate; NAO's value is undocumented)."""
LAB_TONE_GAMMA = 2.0
"""A camera encodes linear light with an exponent of about 1/2 (BT.709's 0.45 with its linear toe is about
1/1.96 overall) where a display decodes with 2.2: the delivered image has a little more contrast in the
mid-tones than the scene's colours on a screen. NAO's own ISP curve is not documented."""
LAB_DISTORTION = "v5"
"""The thesis' measured V5 bottom-camera distortion (section 4.2)."""
LAB_FOCAL_ERROR_PCT = 3.0
LAB_PRINCIPAL_ERROR_PX = 10.0
"""Unit-to-unit spread of a phone-grade camera module: focal length within about 3 %, principal point within
about 10 px of the datasheet's (the thesis' two calibrations differ from the nominal by 1-3 %)."""
LAB_FPS = 2.5
"""Frames per second the thesis measured over the NAO's Wi-Fi (640x480, YUV422)."""
LAB_LATENCY_MS = 30.0
LAB_LATENCY_JITTER_MS = 50.0
"""30-80 ms from exposure to delivery: readout, ISP, NAOqi's buffer and the network (issue 12)."""
LAB_DROP_RATE = 0.05
"""Frames lost or too late over Wi-Fi (an estimate: one in twenty)."""

LAB_CAMERA: Mapping[str, object] = MappingProxyType({
    "yuv422": LAB_YUV422, "auto_exposure": LAB_AUTO_EXPOSURE, "auto_white_balance": LAB_AUTO_WHITE_BALANCE,
    "exposure_target": LAB_EXPOSURE_TARGET, "exposure_step": LAB_EXPOSURE_STEP,
    "white_balance_step": LAB_WHITE_BALANCE_STEP, "exposure_ms": LAB_EXPOSURE_MS, "motion_blur": LAB_MOTION_BLUR,
    "readout_ms": LAB_READOUT_MS, "shot_noise": LAB_SHOT_NOISE, "read_noise": LAB_READ_NOISE,
    "vignetting": LAB_VIGNETTING, "tone_gamma": LAB_TONE_GAMMA, "distortion": LAB_DISTORTION,
    "focal_error_pct": LAB_FOCAL_ERROR_PCT, "principal_error_px": LAB_PRINCIPAL_ERROR_PX, "fps": LAB_FPS,
    "latency_ms": LAB_LATENCY_MS, "latency_jitter_ms": LAB_LATENCY_JITTER_MS, "drop_rate": LAB_DROP_RATE,
})
"""[camera] as a real NAO's: `with_overrides(s, **{f"camera__{k}": v for k, v in LAB_CAMERA.items()})`."""


@dataclass(frozen=True)
class CameraEffects:
    """What the simulated bottom camera does to a clean rendering, and when its frames arrive."""

    noise: float = 2.0
    """Sensor noise, standard deviation in grey levels (0..255), added whatever the signal."""
    blur: float = 0.5
    """Gaussian blur sigma, pixels."""
    exposure: float = 1.0
    """Brightness gain (with auto_exposure: of the scene, which the AE then corrects)."""
    distortion: str = "none"
    """Lens distortion: "none", or the thesis' measured "v5" or "v6" coefficients."""
    yuv422: bool = False
    """Chroma subsampled as in YUV422: colour shared by each horizontal pixel pair."""
    auto_exposure: bool = False
    """An AE loop: the exposure (time, then gain) follows the image's mean brightness over frames."""
    exposure_target: float = LAB_EXPOSURE_TARGET
    """Mean grey level the AE steers to."""
    exposure_step: float = LAB_EXPOSURE_STEP
    """Fraction of the AE's remaining (log) error corrected per frame."""
    auto_white_balance: bool = False
    """A grey-world AWB loop: channel gains that make the image's mean grey, converging over frames."""
    white_balance_step: float = LAB_WHITE_BALANCE_STEP
    """Fraction of the AWB's remaining (log) error corrected per frame."""
    exposure_ms: float = 0.0
    """Exposure time at the clean rendering's brightness, ms; 0: an instantaneous snapshot. The AE lengthens
    it (up to the frame period) before it adds gain."""
    motion_blur: bool = False
    """Blur from the camera turning during the exposure (needs exposure_ms)."""
    readout_ms: float = 0.0
    """Rolling shutter: the time from the first row's exposure to the last's, ms (0: a global shutter)."""
    shot_noise: float = 0.0
    """Photon noise, grey levels at mid grey and unit gain; grows with the square root of the signal."""
    read_noise: float = 0.0
    """Read noise, grey levels at unit gain; grows with the gain, so it dominates in the dark."""
    vignetting: float = 0.0
    """Fraction of brightness lost in the image corners."""
    tone_gamma: float = DISPLAY_GAMMA
    """The camera's tone curve: light decoded from the rendering with a display's 2.2 is encoded again with
    out = (in/255)^(1/gamma); 2.2: the rendering's own curve, no change."""
    focal_error_pct: float = 0.0
    """This robot's focal length differs from the datasheet's by up to this much (seeded), %."""
    principal_error_px: float = 0.0
    """This robot's principal point differs from the image centre by up to this much in x and y (seeded), px."""
    fps: float = CAMERA_FPS
    """Frames per second the robot receives."""
    latency_ms: float = 0.0
    """Least time from a frame's exposure to its delivery, ms."""
    latency_jitter_ms: float = 0.0
    """Extra delivery time, uniform between 0 and this, ms."""
    drop_rate: float = 0.0
    """Fraction of frames that never arrive (the next one is delivered instead)."""

    def __post_init__(self) -> None:
        check_choice(self, "distortion", DISTORTIONS)
        check_ranges(self, CAMERA_RANGES)

    @property
    def calibration(self) -> CameraCalibration | None:
        """The thesis' calibration whose distortion is applied, or None."""
        return THESIS_CALIBRATIONS.get(self.distortion)

    @property
    def own_intrinsics(self) -> bool:
        """Whether each robot's camera matrix differs from the datasheet's (drawn from the seed)."""
        return self.focal_error_pct != 0.0 or self.principal_error_px != 0.0

    @property
    def sensor_effects_on(self) -> bool:
        """Whether any image effect added in issue 12 is on (off: the image is made as it always was)."""
        return (self.yuv422 or self.auto_exposure or self.auto_white_balance or self.motion_blur
                or self.readout_ms > 0 or self.shot_noise > 0 or self.read_noise > 0 or self.vignetting > 0
                or self.tone_gamma != DISPLAY_GAMMA)

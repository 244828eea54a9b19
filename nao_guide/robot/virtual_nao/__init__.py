"""The simulation served as a virtual NAO: NAOqi-shaped services over libqi, backed by the MuJoCo world.

`VirtualNao(scenario).start()` runs the simulated world in real time on its own thread and registers
ALMotion, ALRobotPosture, ALVideoDevice, ALTextToSpeech, ALLeds, ALMemory and ALAudioDevice on a libqi session, with
the call signatures and return shapes of NAOqi 2.x. Anything that talks to a NAO with the `qi` package
(QiRobot, a Choregraphe-style script) can drive it at tcp://127.0.0.1:9559. Blocking calls
(angleInterpolation, say, ...) return futures that the world completes, so no call holds another up.

Differences from a real NAO, on purpose: the torso is fixed at the table, so there are no legs, postures
are StandInit/Stand/StandZero only, and ALMotion.rest() lifts the beaters clear and relaxes the arms
instead of crouching; only the bottom camera exists, at most VGA; getImageRemote's twelve fields come as a
tuple (libqi-python cannot put raw bytes inside a dynamic value; the indices are NAOqi's).

One more service, `NaoGuideSimulation`, is the room rather than the robot: it touches the head, injects
faults (a slow camera, a hot motor), hands over beaters and reports the speech and the hits. Tests,
benchmarks and the simulated visitor use it; the code that drives the robot never does.

With `login=` (and `tls=`), a front door in front of the session checks the user and password that libqi
clients send (`setClientAuthenticatorFactory`), as NAOqi 2.9 does on tcps://; libqi-python has no
server-side authentication of its own.

libqi's own log is silenced when a virtual NAO starts (set $QI_LOG_LEVEL to see it), as in QiRobot's link.

The package: `world` (the simulation on its own clock, NAOqi's argument shapes), `motion` (ALMotion,
ALRobotPosture), `video` (ALVideoDevice), `services` (ALTextToSpeech, ALMemory, ALAudioDevice),
`front_door` (TLS and login) and `server` (VirtualNao, the room service, `serve`).
"""

from __future__ import annotations

from nao_guide.robot.virtual_nao.motion import ALMotion, ALRobotPosture
from nao_guide.robot.virtual_nao.server import NaoGuideSimulation, TlsFiles, VirtualNao, serve
from nao_guide.robot.virtual_nao.services import ALAudioDevice, ALLeds, ALMemory, ALTextToSpeech
from nao_guide.robot.virtual_nao.video import ALVideoDevice, Faults
from nao_guide.robot.virtual_nao.world import NaoqiError, World

__all__ = ["ALAudioDevice", "ALLeds", "ALMemory", "ALMotion", "ALRobotPosture", "ALTextToSpeech", "ALVideoDevice",
           "Faults", "NaoGuideSimulation", "NaoqiError", "TlsFiles", "VirtualNao", "World", "serve"]

"""ALTextToSpeech, ALLeds, ALMemory (keys, events, head touches) and ALAudioDevice of the virtual NAO."""

from __future__ import annotations

import math
import threading
import time
from typing import Any

import qi

from nao_guide.core import nao_model as nm
from nao_guide.robot.naoqi import names as api
from nao_guide.robot.virtual_nao.world import NaoqiError, Pending, World, complete, number

TOUCH_SECONDS = 0.4
"""How long a simulated head touch keeps its sensor at 1.0, s."""

NORMAL_TEMPERATURE = 35.0
"""Motor temperature when nothing is wrong, degrees Celsius."""
MIC_FLOOR = 300.0
MIC_PER_HIT = 40000.0
MIC_DECAY = 0.25
"""ALAudioDevice energy: a floor, plus per hit MIC_PER_HIT x speed^2 (m/s) decaying over MIC_DECAY s."""

@qi.multiThreaded()
class ALTextToSpeech:
    """Speech is recorded with its time (nothing is played aloud); say() lasts as long as speaking would."""

    def __init__(self, world: World, words_per_second: float) -> None:
        self._w = world
        self._rate = words_per_second
        self._language = "English"
        self._volume = 0.8

    def say(self, stringToSay: str) -> Any:
        text = str(stringToSay)
        with self._w.lock:
            self._w.robot.say(text)
            seconds = len(text.split()) / self._rate if self._rate > 0 else 0.0
            pending = Pending(self._w.sim.time + seconds, qi.Promise())
        for listener in list(self._w.speech_listeners):
            listener(text)
        self._w.at(pending.end, lambda: complete(pending))
        return pending.promise.future()

    def stopAll(self) -> None:
        """Speech is not played aloud, so there is nothing to cut short."""

    def getLanguage(self) -> str:
        return self._language

    def setLanguage(self, language: str) -> None:
        if language not in self.getAvailableLanguages():
            raise NaoqiError(f"language '{language}' is not installed; available: English")
        self._language = language

    def getAvailableLanguages(self) -> list[str]:
        return ["English"]

    def getVolume(self) -> float:
        return self._volume

    def setVolume(self, volume: float) -> None:
        self._volume = min(max(number(volume, "volume"), 0.0), 1.0)


class ALLeds:
    """The eye and ear LEDs: each group's colour as last faded to, and every fade with its time."""

    def __init__(self, world: World) -> None:
        self._w = world
        self.colours: dict[str, int] = {}
        self.fades: list[tuple[float, str, int]] = []

    def fadeRGB(self, name: str, rgb: int, duration: float) -> None:
        colour = int(rgb)
        if not 0 <= colour <= 0xFFFFFF:
            raise NaoqiError(f"ALLeds.fadeRGB: colour {rgb!r} is not 0xRRGGBB")
        with self._w.lock:
            self.colours[str(name)] = colour
            self.fades.append((self._w.sim.time, str(name), colour))
        number(duration, "duration")

    def getIntensity(self, name: str) -> float:
        """How bright the group is (its brightest channel, 0-1)."""
        colour = self.colours.get(str(name), 0xFFFFFF)
        return max((colour >> shift) & 0xFF for shift in (16, 8, 0)) / 255.0


class _Subscription:
    """What ALMemory.subscriber(event) returns: an object whose `signal` fires with the event's value."""

    def __init__(self) -> None:
        self.signal = qi.Signal("(m)")


@qi.multiThreaded()
class ALMemory:
    """Keys and events. Joint sensors, stiffness and motor temperatures are read live from the world."""

    def __init__(self, world: World) -> None:
        self._w = world
        self._data: dict[str, tuple[Any, float]] = {}
        self._subs: dict[str, list[_Subscription]] = {}
        self._lock = threading.Lock()
        self.temperatures: dict[str, tuple[float, int]] = {}
        """Per joint (degrees Celsius, status) set by a fault; others are NORMAL_TEMPERATURE, 0."""
        for part in api.TOUCH_PARTS:
            self.insertData(api.touch_key(part), 0.0)

    def _live(self, key: str) -> tuple[bool, Any]:
        for joint in nm.JOINTS:
            if key == api.temperature_status_key(joint):
                return True, self.temperatures.get(joint, (NORMAL_TEMPERATURE, 0))[1]
            if key == api.temperature_key(joint):
                return True, self.temperatures.get(joint, (NORMAL_TEMPERATURE, 0))[0]
            if key in (api.position_key(joint, True), api.position_key(joint, False)):
                with self._w.lock:
                    if key == api.position_key(joint, True):
                        return True, float(self._w.sim.encoder_angles([joint])[0])
                    return True, float(self._w.robot.commanded_positions([joint])[0])
            if key == api.stiffness_key(joint):
                with self._w.lock:
                    return True, float(self._w.robot.stiffness.get(joint, 1.0))
        if key in api.INERTIAL_KEYS:
            with self._w.lock:
                return True, float(self._w.robot.torso_tilt()[api.INERTIAL_KEYS.index(key)])
        return False, None

    def getData(self, key: str) -> Any:
        live, value = self._live(key)
        if live:
            return value
        with self._lock:
            if key not in self._data:
                raise NaoqiError(f"ALMemory: there is no key '{key}'")
            return self._data[key][0]

    def getListData(self, keys: list[str]) -> list[Any]:
        return [self.getData(k) for k in keys]

    def getTimestamp(self, key: str) -> list[Any]:
        value = self.getData(key)
        with self._lock:
            stamp = self._data[key][1] if key in self._data else time.time()
        sec = int(stamp)
        return [value, sec, int((stamp - sec) * 1e6)]

    def insertData(self, key: str, value: Any) -> None:
        with self._lock:
            self._data[key] = (value, time.time())

    def insertListData(self, list: Any) -> None:
        for key, value in list:
            self.insertData(key, value)

    def removeData(self, key: str) -> None:
        with self._lock:
            self._data.pop(key, None)

    def getDataListName(self) -> list[str]:
        with self._lock:
            names = set(self._data)
        for joint in nm.JOINTS:
            names.update((api.temperature_key(joint), api.temperature_status_key(joint), api.position_key(joint),
                          api.position_key(joint, False), api.stiffness_key(joint)))
        return sorted(names)

    def getDataList(self, filter: str) -> list[str]:
        return [k for k in self.getDataListName() if filter in k]

    def raiseEvent(self, name: str, value: Any) -> None:
        self.insertData(name, value)
        with self._lock:
            subs = list(self._subs.get(name, ()))
        for s in subs:
            s.signal(value)

    def subscriber(self, eventName: str) -> _Subscription:
        sub = _Subscription()
        with self._lock:
            self._subs.setdefault(eventName, []).append(sub)
        return sub

    def touch(self, part: str) -> None:
        """A person touches the head: the sensor reads 1.0 for TOUCH_SECONDS and the event fires."""
        if part not in api.TOUCH_PARTS:
            raise NaoqiError(f"no head sensor '{part}'; use {', '.join(api.TOUCH_PARTS)}")
        self.insertData(api.touch_key(part), 1.0)
        self.raiseEvent(api.touch_event(part), 1.0)

        def release() -> None:
            self.insertData(api.touch_key(part), 0.0)
            self.raiseEvent(api.touch_event(part), 0.0)

        self._w.after(TOUCH_SECONDS, release)


@qi.multiThreaded()
class ALAudioDevice:
    """Microphone energy that rises with every hit the world hears (the thesis' loudest-flick test)."""

    def __init__(self, world: World) -> None:
        self._w = world
        self._enabled = False

    def enableEnergyComputation(self) -> None:
        self._enabled = True

    def disableEnergyComputation(self) -> None:
        self._enabled = False

    def _energy(self) -> float:
        if not self._enabled:
            return 0.0
        with self._w.lock:
            now = self._w.sim.time
            events = self._w.sim.hits.since(now - 5 * MIC_DECAY)
        loud = sum((1.0 if e.clean else 0.3) * MIC_PER_HIT * e.speed**2 * math.exp(-(now - e.time) / MIC_DECAY)
                   for e in events if e.kind != "resting")
        return MIC_FLOOR + loud

    def getFrontMicEnergy(self) -> float:
        return self._energy()

    def getRearMicEnergy(self) -> float:
        return self._energy()

    def getLeftMicEnergy(self) -> float:
        return self._energy()

    def getRightMicEnergy(self) -> float:
        return self._energy()

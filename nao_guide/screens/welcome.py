"""Welcome: who the robot is, which robot to use (the simulation or a NAO's address) and which metallophone
it plays (the shipped ones, or the file the command line or $NAO_GUIDE_INSTRUMENT gave)."""

from __future__ import annotations

from typing import ClassVar

from textual import on
from textual.app import ComposeResult
from textual.binding import BindingType
from textual.containers import Center, Horizontal, Vertical
from textual.widgets import Button, Footer, Input, Label, RadioButton, RadioSet, Select, Static

from nao_guide.core.instrument import DEFAULT_INSTRUMENT, load_instrument, shipped_instruments
from nao_guide.screens import keys
from nao_guide.screens.base import FlowScreen
from nao_guide.screens.host import ConnectTo, OpenEditor, OpenHelp, StartFlow


class WelcomeScreen(FlowScreen):
    FLOW_NAME = "welcome"
    BINDINGS: ClassVar[list[BindingType]] = keys.WELCOME

    def compose(self) -> ComposeResult:
        config = self.host.config
        with Vertical(id="welcome"):
            yield Static(self.w("welcome"), id="welcome-text")
            with Horizontal(id="robot-choice"):
                with RadioSet(id="which-robot"):
                    yield RadioButton(self.w("sim"), value=config.simulated, id="sim")
                    yield RadioButton(self.w("nao"), value=not config.simulated, id="nao")
                yield Input(value="" if config.simulated else str(config.robot_url),
                            placeholder="tcp://nao.local:9559", id="address")
            with Horizontal(id="instrument-choice"):
                yield Label(self.w("instrument"))
                yield Select(self._instruments(), value=config.instrument or DEFAULT_INSTRUMENT, allow_blank=False,
                             id="instrument")
            with Center(), Horizontal(id="welcome-buttons"):
                yield Button(self.w("start"), id="start", variant="success")
                yield Button(self.w("editor"), id="editor")
                yield Button(self.w("help"), id="help")
            yield Label("", id="connect-status")
        yield Footer()

    def on_mount(self) -> None:
        self.query_one("#start", Button).focus()

    def _instruments(self) -> list[tuple[str, str]]:
        """(name shown, name or file) of the shipped instruments, and of the configured one if it is a file."""
        options = [(load_instrument(path).name, key) for key, path in shipped_instruments().items()]
        given = self.host.config.instrument
        if given and given not in dict((v, k) for k, v in options):
            options.append((load_instrument(given).name, given))
        return options

    @on(Input.Submitted, "#address")
    def address_given(self) -> None:
        self.query_one("#nao", RadioButton).value = True
        self.action_connect()

    @on(Input.Changed, "#address")
    def address_typed(self, event: Input.Changed) -> None:
        if event.value.strip():
            self.query_one("#nao", RadioButton).value = True

    @on(Button.Pressed)
    def button(self, event: Button.Pressed) -> None:
        if event.button.id == "start":
            self.action_connect()
        elif event.button.id == "editor":
            self.tell_app(OpenEditor())
        elif event.button.id == "help":
            self.tell_app(OpenHelp())

    def action_connect(self) -> None:
        if self.host.connected:
            self.tell_app(StartFlow())
            return
        use_nao = self.query_one("#nao", RadioButton).value
        address = self.query_one("#address", Input).value.strip()
        if use_nao and not address:
            self.connect_failed(self.w("no_address"))
            return
        self.query_one("#start", Button).disabled = True
        self.connect_progress(self.w("connecting", where=address if use_nao else self.w("the_sim")))
        chosen = self.query_one("#instrument", Select).value
        self.tell_app(ConnectTo(address if use_nao else "", chosen if isinstance(chosen, str) else None))

    def connect_progress(self, text: str) -> None:
        self.query_one("#connect-status", Label).update(text)

    def connect_failed(self, reason: str) -> None:
        self.query_one("#start", Button).disabled = False
        label = self.query_one("#connect-status", Label)
        label.update(self.w("failed", reason=reason))
        label.add_class("-problem")

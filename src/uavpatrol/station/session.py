"""The mission the station steers: the map, the operator's instructions, and the flight.

A :class:`Mission` holds what the operator set up (map instructions, before or during a
patrol) and talks to the flight through the runtime's message bus
(:class:`uavpatrol.runtime.bus.MessageBus`): buttons, typed or spoken phrases and
instruction changes become :class:`~uavpatrol.messages.Operator` messages.
The flight is either an external runtime (``uavpatrol fly`` hands its bus to the station)
or a simulated patrol the page starts and stops (a ``patrol_starter``, see
:mod:`uavpatrol.station.simulated`).

Map instructions on the page have ids of their own (1, 2, ...); each is sent to the
runtime as the JSON of :meth:`uavpatrol.control.instructions.Instruction.to_dict` with
the label ``#ID KIND``, so the runtime's status and its ``instruction`` messages
(:class:`~uavpatrol.messages.InstructionProgress`) name the station's instruction:
:meth:`Mission.instruction_progress` turns its marker active, done or missed.
Moving or deleting one during a flight re-sends the whole set (the runtime's queue is
cleared first): an instruction already carried out is not sent again.
"""

from __future__ import annotations

import json
import logging
import math
import threading
from dataclasses import dataclass, replace

from uavpatrol.control.instructions import LEFT_RAD, RIGHT_RAD, Instruction
from uavpatrol.control.phrases import PhraseError, parse_phrase
from uavpatrol.control.state_machine import PatrolEvent
from uavpatrol.messages import Operator
from uavpatrol.errors import UserError
from uavpatrol.station.maps import MapView

log = logging.getLogger(__name__)

MAX_INSTRUCTIONS = 100
TURN_RAD = {"left": LEFT_RAD, "straight": 0.0, "right": RIGHT_RAD}
BUTTON_ACTIONS = {"stop": "stop", "resume": "resume", "return_home": "return"}


@dataclass(frozen=True)
class MapInstruction:
    """One marker on the map: a turn (``kind`` left / straight / right) or an absolute
    heading (``kind`` heading, ``yaw_deg`` CCW from east) at ``(x_m, y_m)`` with an effect
    zone of ``radius_m``; ``status`` pending / active / done / missed."""

    id: int
    x_m: float
    y_m: float
    kind: str
    radius_m: float
    yaw_deg: float | None = None
    status: str = "pending"

    @property
    def label(self) -> str:
        return f"#{self.id} {self.kind}" + (f" {self.yaw_deg:.0f} deg" if self.kind == "heading" else "")

    def instruction(self) -> Instruction:
        """The controller's instruction for this marker."""
        return Instruction(
            turn_rad=TURN_RAD.get(self.kind), yaw_rad=None if self.yaw_deg is None else math.radians(self.yaw_deg),
            point_m=(self.x_m, self.y_m), radius_m=self.radius_m, label=self.label)

    def view(self) -> dict:
        return {"id": self.id, "x_m": self.x_m, "y_m": self.y_m, "kind": self.kind, "yaw_deg": self.yaw_deg,
                "radius_m": self.radius_m, "status": self.status, "label": self.label}


class Mission:
    """The operator's side of one station: thread-safe, called from the server's loop."""

    def __init__(self, map_view: MapView | None = None, bus=None, patrol_starter=None,
                 worlds: tuple = (), models: tuple = ()):
        self.map = map_view
        self.bus = bus
        self.patrol_starter = patrol_starter
        self.worlds = tuple(worlds)
        self.models = tuple(models)
        self.patrol = None
        self.on_change = lambda what: None
        self._lock = threading.RLock()
        self._starting = False
        self._instructions: dict[int, MapInstruction] = {}
        self._next_id = 1
        self._route_status: dict[str, str] = {}
        """What became of the running patrol's planned-route instructions, by label."""

    # ---- views ---------------------------------------------------------------------------
    def options(self) -> dict:
        return {"worlds": list(self.worlds), "models": list(self.models),
                "can_start_patrol": self.patrol_starter is not None}

    def map_view(self) -> dict:
        return self.map.view() if self.map is not None else {"kind": "none", "name": ""}

    def instruction_views(self) -> list[dict]:
        with self._lock:
            return [ins.view() for ins in self._instructions.values()]

    def session_view(self) -> dict:
        """The patrol's state and description; a planned route's instructions carry their ``status``
        (pending, active, done, missed)."""
        patrol = self.patrol
        described = patrol.describe() if patrol is not None else {}
        if described.get("route") is not None:
            with self._lock:
                status = dict(self._route_status)
            route = described["route"]
            described = {**described, "route": {**route, "instructions": [
                {**ins, "status": status.get(ins["label"], "pending")} for ins in route["instructions"]]}}
        return {"running": patrol is not None and patrol.running, "external": self.bus is not None and patrol is None,
                **described}

    # ---- page requests -------------------------------------------------------------------
    def handle(self, msg: dict) -> tuple[bool, str]:
        """Carry out one validated control message (see protocol); returns (ok, what happened)."""
        handler = getattr(self, "_" + msg["type"])
        return handler(msg)

    def _instruction_place(self, msg) -> tuple[bool, str]:
        with self._lock:
            if len(self._instructions) >= MAX_INSTRUCTIONS:
                return False, f"at most {MAX_INSTRUCTIONS} instructions; delete some first"
            (x_m, y_m), snapped = self._snap(msg["x_m"], msg["y_m"])
            ins = MapInstruction(self._next_id, x_m, y_m, msg["kind"], msg["radius_m"], msg.get("yaw_deg"))
            self._next_id += 1
            self._instructions[ins.id] = ins
            self._send_instruction(ins)
        self.on_change("instructions")
        return True, f"instruction {ins.label} placed at ({ins.x_m:.0f}, {ins.y_m:.0f}) m" + snapped + self._placement(ins)

    def _instruction_move(self, msg) -> tuple[bool, str]:
        with self._lock:
            ins = self._instructions.get(msg["id"])
            if ins is None:
                return False, f"there is no instruction #{msg['id']}"
            if ins.status == "done":
                return False, f"instruction {ins.label} was already carried out"
            (x_m, y_m), snapped = self._snap(msg["x_m"], msg["y_m"])
            ins = self._instructions[ins.id] = replace(ins, x_m=x_m, y_m=y_m, status="pending")
            self._resend_all()
        self.on_change("instructions")
        return True, f"instruction {ins.label} moved to ({ins.x_m:.0f}, {ins.y_m:.0f}) m" + snapped + self._placement(ins)

    def _snap(self, x_m: float, y_m: float) -> tuple[tuple[float, float], str]:
        """The marker's point and what was done to it: on a simulator world's map, a point
        within ``JUNCTION_PLACEMENT_M`` of a junction or sharp corner goes onto it (a click
        lands a few metres beside it, and the turn waits for the point and then follows the
        line through it), said as ``" (snapped N m onto junction K)"`` (or ``corner K``);
        elsewhere it stays."""
        roads = getattr(self.map, "roads", None)
        if roads is None:
            return (x_m, y_m), ""
        from uavpatrol.patrol.route import JUNCTION_PLACEMENT_M, nearest_turn_point

        nearest = nearest_turn_point((x_m, y_m), roads)
        if nearest is None or nearest[2] > JUNCTION_PLACEMENT_M or nearest[2] == 0.0:
            return (x_m, y_m), ""
        node, point, distance, kind = nearest
        return point, f" (snapped {distance:.0f} m onto {kind} {node})"

    def _placement(self, ins: MapInstruction) -> str:
        """``"; warning: ..."`` when the map is a simulator world's and the marker lies off
        every junction and sharp corner (:func:`uavpatrol.patrol.route.placement_warning`), else ``""``."""
        roads = getattr(self.map, "roads", None)
        if roads is None:
            return ""
        from uavpatrol.patrol.route import placement_warning

        warning = placement_warning(f"instruction {ins.label}", (ins.x_m, ins.y_m), roads)
        return "" if warning is None else f"; warning: {warning}"

    def _instruction_delete(self, msg) -> tuple[bool, str]:
        with self._lock:
            ins = self._instructions.pop(msg["id"], None)
            if ins is None:
                return False, f"there is no instruction #{msg['id']}"
            self._resend_all()
        self.on_change("instructions")
        return True, f"instruction {ins.label} deleted"

    def _button(self, msg) -> tuple[bool, str]:
        name = msg["name"]
        if self.bus is None:
            return False, "no flight is running; start a patrol first"
        if name in BUTTONS_TURN:
            instruction = Instruction(turn_rad=TURN_RAD[name], label=f"{name} at the next crossing")
            self._operator("instruction", json.dumps(instruction.to_dict()))
            return True, f"{name} at the next crossing"
        self._operator(BUTTON_ACTIONS[name])
        return True, {"stop": "stop: holding position", "resume": "resuming the patrol",
                      "return_home": "returning home"}[name]

    def _phrase(self, msg) -> tuple[bool, str]:
        try:
            understood = parse_phrase(msg["text"])
        except PhraseError as exc:
            return False, str(exc)
        if isinstance(understood, Instruction):
            if self.bus is None:
                return False, f"understood {understood.describe()!r}, but no flight is running; start a patrol first"
            self._operator("instruction", json.dumps(understood.to_dict()))
            return True, f"understood: {understood.describe()}"
        if understood is PatrolEvent.START:
            return False, "understood 'start': choose a world and a model and press Start patrol"
        ok, text = self._button({"name": EVENT_BUTTONS[understood]})
        return ok, f"understood: {text}" if ok else text

    def _patrol_start(self, msg) -> tuple[bool, str]:
        if self.patrol_starter is None:
            return False, "this station follows an external flight; it cannot start a patrol"
        if msg["world"] not in self.worlds:  # never a path a client names: only what the station offers
            return False, (f"world {str(msg['world'])[:60]!r} is not offered by this station; choose one of "
                           f"{', '.join(map(str, self.worlds))}")
        if msg["model"] not in self.models:
            return False, (f"model {msg['model'][:60]!r} is not offered by this station; choose one of "
                           f"{', '.join(self.models)}")
        with self._lock:
            if self._starting or (self.patrol is not None and self.patrol.running):
                return False, "a patrol is already running; stop it first"
            self._starting = True
            sent = dict(self._instructions)
            instructions = [i.instruction() for i in sent.values()]
        try:  # seconds (a world to load): without the lock, so the page's views and inputs go on
            patrol = self.patrol_starter(world=msg["world"], model=msg["model"], altitude_m=msg["altitude_m"],
                                         instructions=instructions)
        except (ValueError, UserError) as exc:
            return False, f"could not start the patrol: {exc}"
        except Exception as exc:  # noqa: BLE001 - the page must hear why; the traceback goes to the log
            log.exception("starting a simulated patrol failed")
            return False, f"could not start the patrol: {type(exc).__name__}: {exc}"
        finally:
            with self._lock:
                self._starting = False
        with self._lock:
            self.patrol = patrol
            self.bus = patrol.bus
            self._instructions = {k: replace(v, status="pending") for k, v in self._instructions.items()}
            self._route_status = {}
            if {k: v.instruction() for k, v in sent.items()} != {
                    k: v.instruction() for k, v in self._instructions.items()}:
                self._resend_all()  # placed, moved or deleted while the patrol was starting
            map_changed = patrol.map is not None and patrol.map is not self.map
            if map_changed:
                self.map = patrol.map
        if map_changed:
            self.on_change("map")
        self.on_change("session")
        return True, f"patrol started: {patrol.describe().get('title', '')}"

    def _patrol_stop(self, msg) -> tuple[bool, str]:
        with self._lock:
            patrol = self.patrol
            if patrol is None or not patrol.running:
                return False, "no patrol is running"
        patrol.stop()  # joins its threads (seconds): without the lock
        self.on_change("session")
        return True, "patrol stopped"

    # ---- runtime side --------------------------------------------------------------------
    def instruction_progress(self, label: str, status: str) -> None:
        """What the runtime reports of the instruction labelled ``label`` (a runtime
        ``instruction`` message's status): a marker's, or one of the patrol's planned route
        (sent to the page with the session); other labels (buttons, phrases, a flight's own
        instructions) are ignored, and so are ``queued`` and ``cancelled`` (a re-sent set is
        cancelled, then queued again: the marker keeps its status)."""
        status = RUNTIME_STATUS.get(status)
        if status is None:
            return
        with self._lock:
            ids = [ins.id for ins in self._instructions.values() if ins.label == label]
            route = (self.patrol.describe().get("route") if self.patrol is not None else None) or {}
            on_route = not ids and any(ins["label"] == label for ins in route.get("instructions", ()))
            changed = on_route and self._route_status.get(label) != status
            if changed:
                self._route_status[label] = status
        for instruction_id in ids:
            self.mark(instruction_id, status)
        if changed:
            self.on_change("session")

    def mark(self, instruction_id: int, status: str) -> None:
        """Record what became of the marker ``instruction_id`` (pending / active / done / missed)."""
        with self._lock:
            ins = self._instructions.get(instruction_id)
            if ins is None or ins.status == status:
                return
            self._instructions[instruction_id] = replace(ins, status=status)
        self.on_change("instructions")

    def _operator(self, action: str, instruction: str | None = None) -> None:
        self.bus.submit_operator(Operator(action=action, instruction=instruction))

    def _send_instruction(self, ins: MapInstruction) -> None:
        if self.bus is not None:
            self._operator("instruction", json.dumps(ins.instruction().to_dict()))

    def _resend_all(self) -> None:
        if self.bus is None:
            return
        self._operator("instruction", None)
        for ins in self._instructions.values():
            if ins.status in ("pending", "active"):
                self._send_instruction(ins)

    def shutdown(self) -> None:
        """Stop a patrol this station started (the server is going down)."""
        with self._lock:
            if self.patrol is not None and self.patrol.running:
                self.patrol.stop()


BUTTONS_TURN = ("left", "straight", "right")
RUNTIME_STATUS = {"active": "active", "done": "done", "missed": "missed", "replaced": "missed"}
"""Runtime instruction status -> marker status (``queued`` and ``cancelled`` change none)."""
EVENT_BUTTONS = {PatrolEvent.STOP: "stop", PatrolEvent.RESUME: "resume", PatrolEvent.RETURN_HOME: "return_home"}

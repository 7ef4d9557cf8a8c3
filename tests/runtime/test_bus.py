import threading

from uavpatrol.runtime.bus import MessageBus
from uavpatrol.messages import Fault, Operator


def _fault(i):
    return Fault(time_s=float(i), fault="stale_frame", severity="warning")


def test_subscription_receives_in_order_and_drops_oldest_when_full():
    bus = MessageBus()
    sub = bus.subscribe(maxlen=3)
    for i in range(5):
        bus.publish(_fault(i))
    assert [m.time_s for m in sub.drain()] == [2.0, 3.0, 4.0]
    assert sub.dropped == 2
    assert sub.get(timeout_s=0.01) is None
    sub.close()
    bus.publish(_fault(9))
    assert sub.drain() == []


def test_failing_callback_does_not_stop_others():
    bus = MessageBus()
    seen = []
    bus.add_callback(lambda m: 1 / 0)
    remove = bus.add_callback(seen.append)
    bus.publish(_fault(1))
    remove()
    bus.publish(_fault(2))
    assert [m.time_s for m in seen] == [1.0]


def test_operator_stop_runs_handler_in_submitter_thread_and_is_queued():
    bus = MessageBus()
    threads = []
    bus.add_stop_handler(lambda: threads.append(threading.get_ident()))
    bus.submit_operator(Operator(action="instruction", instruction="left"))
    assert threads == []
    bus.submit_operator(Operator(action="stop"))
    assert threads == [threading.get_ident()]
    assert [m.action for m in bus.take_operator()] == ["instruction", "stop"]
    assert bus.take_operator() == []


def test_a_late_callback_first_hears_each_instructions_latest_progress():
    from uavpatrol.messages import InstructionProgress

    bus = MessageBus()
    for t, ident, status in [(0.0, 1, "queued"), (0.0, 2, "queued"), (0.1, 1, "active"), (9.0, 1, "done"),
                             (9.0, 2, "active")]:
        bus.publish(InstructionProgress(time_s=t, instruction_id=ident, status=status, label=f"#{ident}"))
    bus.publish(_fault(10))
    seen = []
    bus.add_callback(seen.append)
    assert [(m.instruction_id, m.status, m.time_s) for m in seen] == [(1, "done", 9.0), (2, "active", 9.0)]
    bus.publish(_fault(11))
    assert [m.time_s for m in seen[2:]] == [11.0]   # then what is published from now on

"""How the driver turns an advisory into what a CV does: a restriction as a speed command, a
speed-up above the driver's own desired speed as a raised desired speed (no command)."""

from __future__ import annotations

from advisory.messages import Advisory, Role, SolverStatus
from cvadvisory.sumo.advisories import AdvisoryApplier


class FakeVehicle:
    """A driver whose own desired speed is ``own``; records the calls the applier makes."""

    def __init__(self, own: float) -> None:
        self.own = own
        self.raised_to: float | None = None
        self.calls: list[tuple[str, float]] = []

    def set_speed(self, vid: str, speed: float) -> None:
        self.calls.append(("set_speed", speed))

    def slow_down(self, vid: str, speed: float, duration: float) -> None:
        self.calls.append(("slow_down", speed))

    def allow(self, vid: str, speed: float, horizon_s: float) -> bool:
        self.raised_to = speed if speed > self.own else None
        return self.raised_to is not None

    def desired(self, vid: str) -> float:
        return self.own


def adv(speed: float, status: SolverStatus = SolverStatus.OPTIMAL) -> Advisory:
    return Advisory(
        vehicle_id="v", speed=speed, role=Role.LEADER, platoon_id="p", signal_id="J1", tick=1,
        issued_at=0.0, valid_until=3.0, status=status,
    )  # fmt: skip


def applier(car: FakeVehicle) -> AdvisoryApplier:
    return AdvisoryApplier(car.set_speed, car.slow_down, car.allow, car.desired)


def test_a_restriction_is_a_speed_command() -> None:
    car = FakeVehicle(own=12.0)
    a = applier(car)
    assert a.apply("v", adv(8.0), 3.0, compliant=True)
    assert car.calls == [("slow_down", 8.0)] and car.raised_to is None
    assert a.active == {"v": 3.0}


def test_a_speed_up_raises_the_desired_speed_and_leaves_the_driving_to_the_driver() -> None:
    car = FakeVehicle(own=12.0)
    a = applier(car)
    assert a.apply("v", adv(8.0), 3.0, compliant=True)  # first restricted by a command ...
    assert a.apply("v", adv(14.0), 6.0, compliant=True)  # ... then told to speed up
    assert car.raised_to == 14.0
    assert car.calls == [("slow_down", 8.0), ("set_speed", -1.0)]  # the command is lifted
    assert a.apply("v", adv(14.0), 9.0, compliant=True)
    assert car.calls[-1] == ("set_speed", -1.0) and len(car.calls) == 2  # nothing to lift
    assert a.active == {"v": 9.0}
    a.expire(10.0)  # released: its own desired speed again
    assert car.raised_to is None and a.active == {}


def test_case_i_leaves_a_driver_free_who_is_as_fast_anyway() -> None:
    car = FakeVehicle(own=15.0)
    a = applier(car)
    assert not a.apply("v", adv(14.0, SolverStatus.CASE_I), 3.0, compliant=True)
    assert car.calls == [] and a.active == {}
    slow = FakeVehicle(own=12.0)
    b = applier(slow)
    assert b.apply("v", adv(14.0, SolverStatus.CASE_I), 3.0, compliant=True)
    assert slow.raised_to == 14.0 and slow.calls == []


def test_a_non_compliant_driver_is_never_touched() -> None:
    car = FakeVehicle(own=12.0)
    a = applier(car)
    assert not a.apply("v", adv(8.0), 3.0, compliant=False)
    assert not a.apply("v", adv(14.0), 3.0, compliant=False)
    assert car.calls == [] and car.raised_to is None

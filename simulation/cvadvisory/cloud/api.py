"""The interface the simulation driver (a cloud client, like a CV or an RSU) uses.

Every transport (`inproc`, `local`, `aws`) hands the driver an object satisfying
:class:`CloudSession`; the driver never knows which one it talks to.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Generic, Protocol, TypeVar

from advisory.intersection_map import IntersectionMap
from advisory.messages import BSM, Advisory, PlanPhase, SPaT
from advisory_cloud.models import DEFAULT_TRAJECTORY_BUCKET_S

T = TypeVar("T")


@dataclass(frozen=True)
class ResourceNames:
    """Physical names of the stack's resources (the stack outputs of docs/ARCHITECTURE.md)."""

    trajectory_table: str
    advisory_table: str
    history_table: str
    intersection_table: str
    assigner_function: str
    optimizer_function: str
    spat_failure_queue_url: str
    optimizer_failure_queue_url: str
    tile_size_m: float
    signal_streams: Mapping[str, str]  # signal id -> Kinesis stream name (the served signals)
    trajectory_bucket_s: float = DEFAULT_TRAJECTORY_BUCKET_S  # the location index's time bucket
    spat_stream_prefix: str = ""  # stream = prefix + encoded signal id (advisory_cloud.naming)
    # Who may do what (docs/SECURITY.md): the vehicles' identity pool and role, the enrollment
    # backend's role, and each served signal's controller role (signal id -> role ARN).
    vehicle_identity_pool: str = ""
    vehicle_login_provider: str = ""
    vehicle_role_arn: str = ""
    enrollment_role_arn: str = ""
    signal_controller_roles: Mapping[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class TickTiming:
    """Cloud-side timing of one signal tick, read back from the signal history table."""

    signal_id: str
    tick: int
    spat_put_at: float  # wall clock (epoch s) when the PutRecord returned
    complete: bool  # assigner done and every optimizer of the tick reported
    last_write_at: float | None  # wall clock of the last advisory write of the tick
    platoons: int
    optimizers_expected: int
    optimizers_done: int
    cvs: int
    # Kinesis delivery (mapping poll or push, cloud/delivery.py) that the transport models
    # instead of spending it in wall time: inproc only; 0 where it is in the wall clock.
    delivery_ms: float = 0.0

    @property
    def processing_ms(self) -> float | None:
        """SPaT put -> last advisory of the tick written (the paper's processing time)."""
        if self.last_write_at is None:
            return None
        return max(0.0, (self.last_write_at - self.spat_put_at) * 1000.0) + self.delivery_ms


@dataclass(frozen=True)
class Timed(Generic[T]):
    value: T
    elapsed_s: float  # wall-clock duration of the call (upload or download delay)


class CloudSession(Protocol):
    names: ResourceNames

    def load_intersections(
        self, maps: Sequence[IntersectionMap], plans: Mapping[str, Sequence[PlanPhase]]
    ) -> None:
        """Write the MAP and timing plan of every signal into the intersections table."""
        ...

    def enroll_vehicles(self, vehicle_ids: Sequence[str]) -> Timed[dict[str, str]]:
        """Give each new vehicle its cloud identity (departure); value = vehicle -> identity id,
        the id the cloud knows it by in BSMs and advisories (docs/SECURITY.md)."""
        ...

    def put_bsms(self, bsms: Sequence[BSM]) -> Timed[int]:
        """Each enrolled vehicle writes its own trajectory item (its newest BSM, under its
        identity id); value = items. BSMs carry the driver's vehicle ids."""
        ...

    def remove_vehicles(self, vehicle_ids: Sequence[str]) -> Timed[int]:
        """Each vehicle deletes its own trajectory item (trip end); value = vehicles removed."""
        ...

    def put_spat(self, spat: SPaT) -> Timed[float]:
        """PutRecord on the signal's stream (partition key = signal id); value = wall time after."""
        ...

    def get_advisories(self, vehicle_ids: Sequence[str]) -> Timed[dict[str, Advisory]]:
        """Each vehicle reads its own newest advisory; keyed by the driver's vehicle ids
        (vehicles without one are omitted)."""
        ...

    def wait_for_ticks(
        self, ticks: Mapping[str, tuple[int, float]], timeout_s: float
    ) -> dict[str, TickTiming]:
        """Wait until each signal's tick (signal -> (tick, spat_put_at)) is processed or timeout."""
        ...

    def close(self) -> None: ...

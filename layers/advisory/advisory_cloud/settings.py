"""Function environment (docs/ARCHITECTURE.md), validated once at cold start.

Lambda environment values are strings; the model parses them (lax mode) and applies the same
bounds the core enforces, so a mistyped template parameter fails the cold start with the name
of the offending variable instead of producing odd advisories later.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from advisory.messages import AdvisoryParams

_Name = Annotated[str, Field(min_length=1, max_length=255)]
# Defaults of the tunables come from the core model, so they are stated once.
_D = AdvisoryParams()


class Settings(BaseModel):
    """Every variable the handlers read; field aliases are the environment variable names."""

    model_config = ConfigDict(frozen=True, extra="ignore", populate_by_name=True)

    trajectory_table: _Name = Field(alias="TRAJECTORY_TABLE")
    advisory_table: _Name = Field(alias="ADVISORY_TABLE")
    history_table: _Name = Field(alias="HISTORY_TABLE")
    intersection_table: _Name = Field(alias="INTERSECTION_TABLE")
    optimizer_function: _Name | None = Field(default=None, alias="OPTIMIZER_FUNCTION")
    tile_size_m: float = Field(default=500.0, gt=0.0, alias="TILE_SIZE_M")
    history_ttl_s: float = Field(default=86400.0, gt=0.0, alias="HISTORY_TTL_S")
    # Cap on every MAP approach's speed limit (S_max of the corridor); unset = MAP value.
    speed_limit_mps: float | None = Field(default=None, gt=0.0, le=70.0, alias="SPEED_LIMIT_MPS")

    a_acc: float = Field(default=_D.a_acc, alias="A_ACC")
    a_brk: float = Field(default=_D.a_brk, alias="A_BRK")
    time_gap_s: float = Field(default=_D.time_gap_s, alias="TIME_GAP_S")
    standstill_gap_m: float = Field(default=_D.standstill_gap_m, alias="STANDSTILL_GAP_M")
    leader_min_offset_mps: float = Field(
        default=_D.leader_min_offset, alias="LEADER_MIN_OFFSET_MPS"
    )
    dt_s: float = Field(default=_D.dt_s, alias="DT_S")
    max_bsm_age_s: float = Field(default=_D.max_bsm_age_s, alias="MAX_BSM_AGE_S")
    advisory_validity_s: float = Field(default=_D.advisory_validity_s, alias="ADVISORY_VALIDITY_S")
    max_platoon_size: int = Field(default=_D.max_platoon_size, alias="MAX_PLATOON_SIZE")
    platoon_split_headway_s: float = Field(
        default=_D.platoon_split_headway_s, alias="PLATOON_SPLIT_HEADWAY_S"
    )
    discharge_headway_s: float = Field(default=_D.discharge_headway_s, alias="DISCHARGE_HEADWAY_S")
    max_green_windows: int = Field(default=_D.max_green_windows, alias="MAX_GREEN_WINDOWS")
    green_release_s: float = Field(default=_D.green_release_s, alias="GREEN_RELEASE_S")

    @classmethod
    def from_env(cls, env: Mapping[str, str]) -> Settings:
        """Validate the environment (raises pydantic.ValidationError naming the variable)."""
        settings = cls.model_validate(dict(env))
        try:  # the core model's bounds are checked at cold start too, named by variable
            settings.advisory_params()
        except ValidationError as err:
            bad = sorted({_param_env(str(e["loc"][0])) for e in err.errors() if e["loc"]})
            raise ValueError(f"invalid environment {', '.join(bad)}: {err}") from err
        return settings

    def advisory_params(self) -> AdvisoryParams:
        return AdvisoryParams(
            a_acc=self.a_acc,
            a_brk=self.a_brk,
            time_gap_s=self.time_gap_s,
            standstill_gap_m=self.standstill_gap_m,
            leader_min_offset=self.leader_min_offset_mps,
            dt_s=self.dt_s,
            max_bsm_age_s=self.max_bsm_age_s,
            advisory_validity_s=self.advisory_validity_s,
            max_platoon_size=self.max_platoon_size,
            platoon_split_headway_s=self.platoon_split_headway_s,
            discharge_headway_s=self.discharge_headway_s,
            max_green_windows=self.max_green_windows,
            green_release_s=self.green_release_s,
        )


def _param_env(param: str) -> str:
    """Environment variable of an AdvisoryParams field."""
    field = "leader_min_offset_mps" if param == "leader_min_offset" else param
    info = Settings.model_fields.get(field)
    return info.alias if info is not None and info.alias else param

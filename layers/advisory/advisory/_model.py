"""The strict pydantic base of every wire model, shared by ``messages`` and ``intersection_map``.

Frozen, no extra fields, and ``allow_inf_nan=False``: NaN and +-inf are rejected everywhere.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class _Strict(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

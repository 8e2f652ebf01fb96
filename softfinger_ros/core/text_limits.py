# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Bounds on the text a user sees: reasons in logs, solver_status and /diagnostics."""

REASON_LIMIT = 200   # [characters] of a reason in logs, solver_status and /diagnostics


def truncate(text: str, limit: int = REASON_LIMIT) -> str:
    """``text`` cut to ``limit`` characters, saying how many were cut (reasons can quote input)."""
    if len(text) <= limit:
        return text
    return f'{text[:limit]}... [{len(text) - limit} more characters cut]'

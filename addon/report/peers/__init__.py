"""Peers: other texture filters measured in the same run as ffmip's modes.

A peer is a module with

- ``FAMILY``: its name on the page and its ModeSpecs' ``family`` ("oiio",
  "cycles");
- ``results(ctx, scene) -> list[ModeResult]``: one result per configuration
  it runs on ``scene`` (``spec.options`` None, ``spec.family`` its FAMILY,
  colours (n, C) in ``scene.quads``' order, its own timings filled in), or
  :class:`PeerUnavailable` when it cannot run here.

The core (:mod:`ffmip.report.measure`) computes every peer result's error
against ffmip's reference, as for ffmip's own modes; a peer never reports
its own error. :data:`PEERS` is the list the report runs.
"""

from __future__ import annotations

from typing import Protocol

from ..context import ModeResult, ReportContext, Scene


class PeerUnavailable(Exception):
    """The peer cannot run here; ``reason`` says why and how to make it run
    (e.g. "libopenimageio-dev not installed: apt-get install
    libopenimageio-dev"), and the page prints it."""

    def __init__(self, reason: str):
        super().__init__(reason)
        self.reason = reason


class Peer(Protocol):
    """What a peer module provides (a module satisfies it structurally)."""

    FAMILY: str

    def results(self, ctx: ReportContext, scene: Scene) -> list[ModeResult]: ...


def peer_name(peer) -> str:
    """The peer's FAMILY, the name the page and the reasons use."""
    return peer.FAMILY


# Last: the peer modules import PeerUnavailable and peer_name from here.
from . import cycles, oiio  # noqa: E402

#: The peer modules the report runs, in page order.
PEERS: list = [oiio, cycles]

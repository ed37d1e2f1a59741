"""Command-line options that `cqdc run` and the experiments share (one wording each)."""

from __future__ import annotations

import argparse


def add_link_contacts(parser: argparse.ArgumentParser) -> None:
    """``--link-contacts``: the model also pairs the object with the distal finger links."""
    parser.add_argument("--link-contacts", action="store_true",
                        help="the model also pairs the object with the distal finger links")


def add_pd_prediction(parser: argparse.ArgumentParser) -> None:
    """``--pd-prediction {free,contact}``: `JointPDParams.prediction`."""
    parser.add_argument("--pd-prediction", default="free", choices=("free", "contact"),
                        help="the joint PD's predicted state: free motion (default) or fingertips "
                             "kept on the object they touch (JointPDParams.prediction)")


def add_torque_limit(parser: argparse.ArgumentParser) -> None:
    """``--torque-limit``: `PyBulletSettings.torque_limit` (None: the plant's default)."""
    parser.add_argument("--torque-limit", type=float, default=None,
                        help="joint torque limit of the simulated hand [N m] (default: "
                             "PyBulletSettings.torque_limit, the real Allegro's 0.7)")


def add_workers(parser: argparse.ArgumentParser) -> None:
    """``--workers``: local processes of a study."""
    parser.add_argument("--workers", type=int, default=None,
                        help="local worker processes (default: one per core)")

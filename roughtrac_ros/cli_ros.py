"""The CLI commands that need rclpy (imported only when one of them runs)."""

from __future__ import annotations

import argparse


def cmd_replay_live(args: argparse.Namespace) -> int:
    """``roughtrac replay BAG --live``."""
    from .bag.live import replay_live

    return replay_live(args.bag, rate=args.rate, loop=args.loop, wait=args.wait, ros_args=args.ros_args)


def cmd_record(args: argparse.Namespace) -> int:
    """``roughtrac record TOPIC… -o OUT``."""
    from .bag.live import record

    return record(args.topics, args.out, storage=args.storage, duration=args.duration, wait=args.wait,
                  overwrite=args.overwrite, ros_args=args.ros_args)

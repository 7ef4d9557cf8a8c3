"""``uavpatrol train``: train UAVPatrolNet or a baseline on labeled folders."""

from __future__ import annotations

import argparse
import json

from uavpatrol.cli.common import add_quiet
from uavpatrol.errors import UserError

EPILOG = """\
examples:
  uavpatrol train --data labeled/seed0 labeled/seed1 labeled/seed2 --model uavpatrolnet --out runs/upn
  # the same command again resumes runs/upn from its last.pt
  # CPU-sized compact UAVPatrolNet (~5 MB, <= 2 ms inference):
  uavpatrol train --data labeled/seed* --out runs/upn-compact --batch-size 32 --epochs 30 --threads 2 \\
      --model-arg head_channels=16 --model-arg direction_hidden=[256,100] --model-arg translation_hidden=256
  # several GPUs or nodes:
  torchrun --nproc_per_node 4 -m uavpatrol.cli.main train --data ... --out runs/upn --device cuda
"""


def parse_model_arg(text: str) -> tuple[str, object]:
    """``KEY=VALUE`` with VALUE read as JSON when it parses (numbers, lists), else a string."""
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"--model-arg wants KEY=VALUE, got {text!r}")
    try:
        return key, json.loads(value)
    except json.JSONDecodeError:
        return key, value


BRANCH_WEIGHT = 0.8
"""``training.losses.LossConfig.branch_weight``, copied so that ``--help`` loads no torch."""


def register(subparsers) -> None:
    p = subparsers.add_parser("train", help="train a model on labeled folders", epilog=EPILOG,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", nargs="+", required=True, metavar="DIR", help="labeled folders (one per recording)")
    p.add_argument("--val-data", nargs="+", default=[], metavar="DIR",
                   help="validation folders (default: split --data by recording)")
    p.add_argument("--val-fraction", type=float, default=0.2,
                   help="share of frames (whole recordings) held out for validation (default 0.2)")
    p.add_argument("--model", default="uavpatrolnet", choices=["uavpatrolnet", "dronet", "trailnet", "resnet6"],
                   help="network to train (default uavpatrolnet)")
    p.add_argument("--model-arg", action="append", type=parse_model_arg, default=[], metavar="KEY=VALUE",
                   help="a build argument of the model (see its Config class), repeatable")
    p.add_argument("--out", required=True, metavar="RUN", help="run folder (resumed if it holds last.pt)")
    p.add_argument("--epochs", type=int, default=250, help="epochs (default 250, the authors')")
    p.add_argument("--batch-size", type=int, default=5, help="batch size per process (default 5, the authors')")
    p.add_argument("--lr", type=float, default=1e-4, help="Nadam learning rate (default 1e-4)")
    p.add_argument("--seed", type=int, default=0, help="seed of the split, initialisation and augmentation (default 0)")
    p.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"],
                   help="PyTorch device (default auto: cuda if available)")
    p.add_argument("--threads", type=int, default=None, help="CPU threads for PyTorch (default: its own)")
    p.add_argument("--direction-weight", type=float, default=1.0, help="weight of the direction loss (default 1)")
    p.add_argument("--translation-weight", type=float, default=1.0,
                   help="weight of the translation loss (default 1)")
    p.add_argument("--branch-weight", type=float, default=BRANCH_WEIGHT,
                   help="weight of each branch target of a frame before a junction against its label's 1 (default "
                        "0.8: at a 3-branch crossing the label's road keeps 0.38 of the mixture, the others 0.31)")
    p.add_argument("--no-augment", action="store_true", help="train on the views as they are")
    p.add_argument("--max-rotation", type=float, default=12.0, metavar="DEG",
                   help="rotation augmentation range +-DEG, as if the drone had yawed (default 12; 0 = off)")
    p.add_argument("--frame-step", type=int, default=1,
                   help="train on every N-th labeled frame of each recording (consecutive frames are "
                        "near-duplicates; default 1)")
    p.add_argument("--init", metavar="RUN_OR_PT",
                   help="start from these weights (fine-tuning); without --model-arg the checkpoint's are used")
    add_quiet(p)
    p.add_argument("--balance", type=float, default=0.0, metavar="S",
                   help="direction balancing in [0, 1]: draw rare large |direction| labels (turns) more "
                        "often (default 0: uniform)")
    p.add_argument("--freeze-batchnorm", action="store_true",
                   help="keep the batch-norm statistics of --init (fine-tuning on a few recordings)")
    p.add_argument("--allow-unfinished", action="store_true",
                   help="also train on label folders whose labelling was interrupted (warned; refused by default)")
    p.add_argument("--lr-schedule", default="constant", choices=["constant", "cosine"],
                   help="constant lr, or cosine decay to 5%% of --lr over the epochs (default constant)")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from uavpatrol.data.augment import AugmentConfig
    from uavpatrol.training.losses import LossConfig
    from uavpatrol.training.run import TrainConfig, train

    try:
        loss = LossConfig(direction_weight=args.direction_weight, translation_weight=args.translation_weight,
                          branch_weight=args.branch_weight)
        augment = AugmentConfig(enabled=not args.no_augment, max_rotation_deg=args.max_rotation)
    except ValueError as exc:
        raise UserError(f"{exc} (check --direction-weight, --translation-weight, --branch-weight and "
                        "--max-rotation)") from exc
    model_args = dict(args.model_arg)
    if args.init and not model_args:
        from uavpatrol.models.checkpoint import read_checkpoint, resolve_checkpoint_path

        model_args = read_checkpoint(resolve_checkpoint_path(args.init))["model_args"]
    config = TrainConfig(
        data=tuple(args.data), out=args.out, model=args.model, model_args=model_args, init=args.init,
        frame_step=args.frame_step, balance=args.balance, lr_schedule=args.lr_schedule,
        freeze_batchnorm=args.freeze_batchnorm, allow_unfinished=args.allow_unfinished,
        val_data=tuple(args.val_data), val_fraction=args.val_fraction, epochs=args.epochs,
        batch_size=args.batch_size, lr=args.lr, seed=args.seed, device=args.device, threads=args.threads,
        progress=not args.quiet, loss=loss, augment=augment,
    )
    summary = train(config)
    print(f"run {summary['run']}: best loss {summary['best_val_loss']:.4f} at epoch {summary['best_epoch']}")
    return 0

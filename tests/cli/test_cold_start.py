"""`uavpatrol --help` and argument errors load no heavy library: every subcommand imports
what it needs inside its handler."""
import subprocess
import sys

HEAVY = ("numpy", "cv2", "torch", "starlette", "uvicorn", "matplotlib", "av", "onnx", "onnxruntime",
         "pymavlink", "websockets", "tifffile", "osmium", "tqdm")

PROBE = f"""
import sys
from uavpatrol.cli.main import build_parser, main
parser = build_parser()
commands = sorted(parser._subparsers._group_actions[0].choices)
try:
    main(sys.argv[1:])
except SystemExit as exc:
    code = exc.code
print(code, ",".join(commands), ",".join(m for m in {HEAVY!r} if m in sys.modules), sep="|")
"""


def probe(*argv):
    result = subprocess.run([sys.executable, "-c", PROBE, *argv], capture_output=True, text=True, timeout=60)
    code, commands, heavy = result.stdout.strip().splitlines()[-1].split("|")
    return int(code), commands.split(","), [m for m in heavy.split(",") if m], result.stderr


def test_help_loads_no_heavy_library_and_lists_every_command():
    code, commands, heavy, _ = probe("--help")
    assert (code, heavy) == (0, [])
    assert {"bench", "dataset", "evaluate", "fly", "label", "patrol", "predict", "simulate", "station",
            "train"} <= set(commands)


def test_argument_errors_load_no_heavy_library():
    code, _, heavy, stderr = probe("fly", "--altitude", "high")
    assert (code, heavy) == (2, []) and "argument --altitude: invalid float value: 'high'" in stderr
    code, _, heavy, stderr = probe("label", "video.mp4", "--box", "1,2,3,4", "--out", "x", "--method", "slow")
    assert (code, heavy) == (2, []) and "invalid choice: 'slow' (choose from 'fast', 'sift-full')" in stderr
    code, _, heavy, _ = probe("bench", "--help")
    assert (code, heavy) == (0, [])


def test_the_clis_copies_of_library_constants_match_the_library():
    from uavpatrol.cli import evaluate, label, train
    from uavpatrol.evaluation.runner import DEFAULT_BATCH_SIZE
    from uavpatrol.labeling.pipeline import METHODS
    from uavpatrol.training.losses import LossConfig

    assert label.METHODS == METHODS and evaluate.BATCH_SIZE == DEFAULT_BATCH_SIZE
    assert train.BRANCH_WEIGHT == LossConfig().branch_weight

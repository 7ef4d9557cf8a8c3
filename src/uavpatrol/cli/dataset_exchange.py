"""``uavpatrol dataset export|import``: labelled recordings as a Hugging Face imagefolder
dataset that dataset tools read, and back (:mod:`uavpatrol.data.imagefolder`)."""

from __future__ import annotations

FORMATS = ("imagefolder",)


def register_exchange(commands) -> None:
    """The ``export`` and ``import`` commands of the ``dataset`` group (:mod:`uavpatrol.cli.dataset`)."""
    export = commands.add_parser(
        "export", help="write labelled folders as one Hugging Face imagefolder dataset",
        description="Write labelled folders (of `uavpatrol label`) as one dataset other tools read: "
                    "OUT/metadata.jsonl (one object per frame: file_name, recording, direction, translation, ...), "
                    "OUT/RECORDING/images/ and a README.md dataset card; "
                    "datasets.load_dataset('imagefolder', data_dir=OUT) loads it. `dataset import` gives the "
                    "folders back exactly.")
    export.add_argument("datasets", nargs="+", metavar="DATASET",
                        help="labelled folders (their names name the recordings)")
    export.add_argument("--out", required=True, help="output folder (replaced if it exists)")
    export.add_argument("--format", choices=FORMATS, default="imagefolder",
                        help="dataset layout (default imagefolder: images + metadata.jsonl)")
    export.set_defaults(handler=run_export)

    imp = commands.add_parser(
        "import", help="an imagefolder dataset (ours or another's) -> labelled folders for training",
        description="Write every recording of an imagefolder dataset as a labelled folder OUT/RECORDING "
                    "(labels.csv, images/, and what the export carried: meta.json, skipped.csv ...). A dataset "
                    "that uavpatrol did not write needs direction and/or translation fields in its metadata.jsonl.")
    imp.add_argument("root", metavar="DATASET_ROOT", help="folder holding metadata.jsonl")
    imp.add_argument("--out", required=True, help="output root, one folder per recording (replaced if it exists)")
    imp.add_argument("--format", choices=FORMATS, default="imagefolder", help="dataset layout (default imagefolder)")
    imp.set_defaults(handler=run_import)


def run_export(args) -> int:
    from uavpatrol.data.imagefolder import export_imagefolder

    counts = export_imagefolder(args.datasets, args.out)
    print(f"exported {sum(counts.values())} labelled frames of {len(counts)} recording(s) -> {args.out} "
          f"({args.format})")
    return 0


def run_import(args) -> int:
    from uavpatrol.data.imagefolder import import_imagefolder

    counts = import_imagefolder(args.root, args.out)
    for name, count in counts.items():
        print(f"  {args.out}/{name}: {count} labelled frames")
    print(f"imported {sum(counts.values())} labelled frames of {len(counts)} recording(s) -> {args.out}")
    return 0

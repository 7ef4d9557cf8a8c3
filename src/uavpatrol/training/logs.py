"""Training logs: RUN/log.csv (one row per epoch) and TensorBoard events (RUN/tensorboard)."""

from __future__ import annotations

import csv
from pathlib import Path

CSV_COLUMNS = ("epoch", "train_loss", "train_direction", "train_translation", "val_loss", "val_direction",
               "val_translation", "lr", "seconds", "samples_per_s", "best")


class EpochLog:
    """Appends epoch rows to ``log.csv`` and scalars to TensorBoard.

    On resume from epoch ``start_epoch``, rows and events after it (written by the killed
    run after its last checkpoint) are dropped first, so the logs match the checkpoint.
    """

    def __init__(self, run_dir: Path, start_epoch: int):
        from torch.utils.tensorboard import SummaryWriter

        self.path = Path(run_dir) / "log.csv"
        rows = []
        if self.path.exists():
            with open(self.path, newline="") as f:
                rows = [r for r in csv.DictReader(f) if int(r["epoch"]) <= start_epoch]
        with open(self.path, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=CSV_COLUMNS)
            writer.writeheader()
            writer.writerows(rows)
        self.tensorboard = SummaryWriter(str(Path(run_dir) / "tensorboard"), purge_step=start_epoch + 1)

    def write(self, row: dict) -> None:
        with open(self.path, "a", newline="") as f:
            csv.DictWriter(f, fieldnames=CSV_COLUMNS).writerow({k: row.get(k, "") for k in CSV_COLUMNS})
        for key, value in row.items():
            if key != "epoch" and isinstance(value, (int, float)) and value == value:
                group, _, name = key.partition("_")
                self.tensorboard.add_scalar(f"{group}/{name}" if name else key, value, row["epoch"])
        self.tensorboard.flush()

    def close(self) -> None:
        self.tensorboard.close()

"""Draw the pictures of docs/: the architecture, the convention, the simulator frame, the watchdog.

Run from the repository root (each picture is written as a small palette PNG)::

    .venv/bin/python docs/images/make_images.py drawings
    # a simulator frame with its navigator box, training crop and flight view:
    .venv/bin/uavpatrol simulate observe --world 7 --seed 1 --frames 2 --width 960 --height 540 --out /tmp/obs
    .venv/bin/python docs/images/make_images.py frame /tmp/obs
    # a world map:
    .venv/bin/uavpatrol simulate map --world 7 --out /tmp/map7.png --metres-per-px 2.2
    .venv/bin/python docs/images/make_images.py png /tmp/map7.png docs/images/map-world7.png

Every sign drawn here is the one of src/uavpatrol/geometry/conventions.py.
"""

from __future__ import annotations

import io
import math
import sys
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Arc, FancyArrowPatch, FancyBboxPatch, Rectangle
from PIL import Image

HERE = Path(__file__).resolve().parent


def save_png(image_rgb: np.ndarray, out: Path, colours: int = 192) -> Path:
    """An RGB uint8 image as a palette PNG (small files for the docs)."""
    Image.fromarray(image_rgb).quantize(colours, method=Image.Quantize.FASTOCTREE).save(out, optimize=True)
    print(f"{out}: {out.stat().st_size // 1024} KB")
    return out


def save_figure(fig: Figure, out: Path, dpi: int = 110, colours: int = 96) -> Path:
    FigureCanvasAgg(fig)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    buffer.seek(0)
    return save_png(np.asarray(Image.open(buffer).convert("RGB")), out, colours)


def _box(ax, x, y, w, h, title, lines, colour):
    ax.add_patch(FancyBboxPatch((x, y), w, h, boxstyle="round,pad=0.02,rounding_size=0.12",
                                facecolor=colour, edgecolor="#333333", linewidth=1.2))
    ax.text(x + w / 2, y + h - 0.17, title, ha="center", va="top", fontsize=10.5, weight="bold")
    ax.text(x + w / 2, y + h - 0.52, "\n".join(lines), ha="center", va="top", fontsize=8.2, linespacing=1.35)


def _arrow(ax, start, end, text="", colour="#222222", offset=(0.0, 0.12), style="-|>", ls="-", rad=0.0):
    ax.add_patch(FancyArrowPatch(start, end, arrowstyle=style, mutation_scale=14, color=colour, linewidth=1.6,
                                 linestyle=ls, connectionstyle=f"arc3,rad={rad}"))
    if text:
        mx, my = (start[0] + end[0]) / 2 + offset[0], (start[1] + end[1]) / 2 + offset[1]
        ax.text(mx, my, text, ha="center", va="bottom", fontsize=7.8, color=colour, style="italic")


def architecture(out: Path) -> Path:
    """The data flow: footage -> labels -> dataset -> model; at run time link -> policy -> control -> link."""
    fig = Figure(figsize=(13.0, 8.1))
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(0, 13)
    ax.set_ylim(-0.55, 7.6)
    ax.axis("off")
    learn, fly, sim, ui = "#dbe9f6", "#e3f2dc", "#fbe9d0", "#efe0f3"
    ax.text(0.2, 7.35, "Learning from footage (offline)", fontsize=12, weight="bold", color="#1f4e79")
    ax.text(0.2, 3.9, "Flying (10 Hz, live)", fontsize=12, weight="bold", color="#2e6b1f")

    w, h, y = 2.3, 1.55, 5.35
    _box(ax, 0.2, y, w, h, "video", ["drone footage of a walker", "(1080p / 4K, any drone)", "or sim: simulate observe",
                                     "video.mp4 + truth.csv"], sim)
    _box(ax, 2.85, y, w, h, "labeling/", ["uavpatrol label, label-batch", "track navigator + homography",
                                          "-> direction, translation", "label-eval vs truth.csv"], learn)
    _box(ax, 5.5, y, w, h, "dataset folder", ["labels.csv, images/ (400x100)", "skipped.csv, meta.json",
                                              "data/: reader, preprocess,", "augment, split by recording"], learn)
    _box(ax, 8.15, y, w, h, "training/ + models/", ["uavpatrol train (torchrun)", "UAVPatrolNet + baselines",
                                                    "RUN/best.pt, log.csv", "uavpatrol export -> .onnx"], learn)
    _box(ax, 10.8, y, 2.0, h, "evaluation/", ["uavpatrol evaluate:", "Table I, Fig. 4, Fig. 6;", "uavpatrol patrol,",
                                              "patrol-bench (sim)"], learn)
    for x0 in (0.2, 2.85, 5.5, 8.15):
        _arrow(ax, (x0 + w + 0.02, y + h / 2), (x0 + 2.65 - 0.02, y + h / 2))
    ax.text(1.35, 4.95, "dataset build = observe + label, in parallel", fontsize=7.8, ha="left", color="#7a4b00")

    ax.add_patch(FancyBboxPatch((5.1, 0.35), 7.75, 2.45, boxstyle="round,pad=0.02,rounding_size=0.15",
                                facecolor="#f3f9f0", edgecolor="#2e6b1f", linewidth=1.2, linestyle="--"))
    ax.text(5.25, 2.62, "runtime/loop: one tick per new frame (10 Hz); watchdog: hold after 300 ms without a frame,"
                        " 1 s of silence", fontsize=8.2, color="#2e6b1f", va="center")
    yb, hb = 0.6, 1.75
    _box(ax, 0.2, yb, 1.75, hb, "drone", ["simulate-serve,", "PX4 / ArduPilot,", "DJI app"], sim)
    _box(ax, 2.45, yb, 2.3, hb, "link/", ["sim | mavlink | djiapp", "frames + telemetry in,", "velocity + yaw rate out;",
                                         "hold / return / land"], fly)
    _box(ax, 5.4, yb, 3.0, hb, "policy/base", ["data.preprocess (the same", "function as in training)",
                                                  "-> network -> mixture", "+ translation (or oracle)"], fly)
    _box(ax, 9.2, yb, 3.4, hb, "runtime/pilot + control/", ["watchdog, operator stop,", "candidates, instruction,",
                                                            "speed / yaw rate / lateral,", "limits, geofence, home"], fly)
    _arrow(ax, (1.97, yb + hb * 0.72), (2.43, yb + hb * 0.72), "")
    _arrow(ax, (2.43, yb + hb * 0.28), (1.97, yb + hb * 0.28), "")
    ax.text(2.2, yb + hb * 0.5, "video,\ntelemetry\n\ncommands", fontsize=6.8, ha="center", va="center",
            color="#7a4b00", style="italic")
    _arrow(ax, (4.77, yb + hb * 0.72), (5.38, yb + hb * 0.72), "frame")
    _arrow(ax, (8.42, yb + hb * 0.72), (9.18, yb + hb * 0.72), "prediction")
    _arrow(ax, (10.9, yb - 0.02), (3.6, yb - 0.02), "command: body frame, clipped to the limits", "#2e6b1f",
           (0, -0.95), rad=-0.12)

    _arrow(ax, (8.9, y - 0.02), (6.9, yb + hb + 0.02), "model file:\nRUN / .pt / .onnx", "#1f4e79", (-0.75, 0.1))
    _box(ax, 9.0, 3.0, 3.85, 0.95, "runtime/bus -> station/ (web page)", [], ui)
    ax.text(10.92, 3.4, "out: telemetry, frame, prediction, command, status, fault", fontsize=7.6, ha="center")
    ax.text(10.92, 3.15, "in: operator stop / resume / return / instruction", fontsize=7.6, ha="center",
            color="#6a1b7a")
    _arrow(ax, (10.9, 2.98), (10.9, 2.82), "", "#6a1b7a", style="<|-|>")
    ax.text(9.05, 4.1, "+ flight log (JSON lines, replayable)", fontsize=7.8, color="#6a1b7a")
    ax.text(0.2, 3.25, "sim/: worlds, footage with exact truth, PatrolEnv,", fontsize=8, color="#7a4b00")
    ax.text(0.2, 3.0, "simulate-serve = a drone over the real protocols", fontsize=8, color="#7a4b00")
    ax.text(0.2, 2.72, "geometry/conventions.py: one sign convention for all", fontsize=8, color="#333333")
    return save_figure(fig, out)


def _arc_arrow(ax, centre, radius, start_deg, end_deg, colour, text, text_at_deg, text_r=1.18):
    ax.add_patch(Arc(centre, 2 * radius, 2 * radius, theta1=min(start_deg, end_deg), theta2=max(start_deg, end_deg),
                     color=colour, linewidth=1.6))
    tip = math.radians(end_deg)
    before = math.radians(end_deg - math.copysign(6, end_deg - start_deg))
    ax.add_patch(FancyArrowPatch((centre[0] + radius * math.cos(before), centre[1] + radius * math.sin(before)),
                                 (centre[0] + radius * math.cos(tip), centre[1] + radius * math.sin(tip)),
                                 arrowstyle="-|>", mutation_scale=12, color=colour, linewidth=1.4))
    t = math.radians(text_at_deg)
    ax.text(centre[0] + text_r * radius * math.cos(t), centre[1] + text_r * radius * math.sin(t), text,
            color=colour, fontsize=9, ha="center", va="center")


def conventions(out: Path) -> Path:
    """Image frame (direction, translation, u/v) beside the world frame (ENU, yaw, yaw rate, body axes)."""
    fig = Figure(figsize=(12.5, 5.6))
    left = fig.add_axes((0.02, 0.04, 0.55, 0.86))
    right = fig.add_axes((0.60, 0.04, 0.38, 0.86))
    fig.text(0.03, 0.95, "Camera image: direction and translation", fontsize=12, weight="bold")
    fig.text(0.61, 0.95, "World, seen from above: ENU metres", fontsize=12, weight="bold")

    ax = left
    W, H = 16.0, 9.0
    ax.set_xlim(-1.3, W + 0.4)
    ax.set_ylim(H + 0.9, -1.6)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.add_patch(Rectangle((0, 0), W, H, facecolor="#f4f4f4", edgecolor="#333333", linewidth=1.5))
    band_top = H * (1 - 100 / 225)
    ax.add_patch(Rectangle((0, band_top), W, H - band_top, facecolor="#d7ecd2", edgecolor="#2e6b1f", linewidth=1.2))
    ax.text(0.2, band_top + 0.35, "the network's view (100/225 of the height): labels refer to its bottom row",
            fontsize=8.5,
            color="#2e6b1f", va="top")
    ax.add_patch(FancyArrowPatch((0, 0), (2.4, 0), arrowstyle="-|>", mutation_scale=12, color="black", lw=1.4))
    ax.add_patch(FancyArrowPatch((0, 0), (0, 2.4), arrowstyle="-|>", mutation_scale=12, color="black", lw=1.4))
    ax.text(2.55, 0, "u [px]", va="center", fontsize=9)
    ax.text(0, 2.8, "v [px]", ha="center", fontsize=9)
    ax.text(-0.15, -0.25, "(0, 0)", ha="right", va="bottom", fontsize=8)

    origin = ((W - 0.0) / 2, H)
    r = 5.2
    ax.plot([origin[0], origin[0]], [origin[1], origin[1] - r - 0.4], color="#777777", ls="--", lw=1.2)
    ax.text(origin[0] + 0.15, origin[1] - r - 0.55, "image-up: direction 0", fontsize=8.5, color="#555555")
    for deg, colour, label in ((30, "#c0392b", "direction +1/3\n(30 deg LEFT:\n+ = counter-clockwise)"),
                               (-45, "#1f4e79", "direction -0.5\n(45 deg RIGHT)")):
        a = math.radians(deg)
        tip = (origin[0] - r * math.sin(a), origin[1] - r * math.cos(a))
        ax.add_patch(FancyArrowPatch(origin, tip, arrowstyle="-|>", mutation_scale=16, color=colour, lw=2.0))
        ax.text(tip[0] - 0.1 * np.sign(deg), tip[1] - 0.3, label, color=colour, fontsize=9,
                ha="right" if deg > 0 else "left", va="bottom")
    for deg in (30, -45):
        a0, a1 = 90.0, 90.0 + deg
        ax.add_patch(Arc(origin, 4.2, 4.2, theta1=min(-a0, -a1), theta2=max(-a0, -a1), color="#555555", lw=1.0))

    for t in (-1.0, -0.5, 0.0, 0.5, 1.0):
        x = (t + 1) / 2 * W
        ax.plot([x, x], [H, H + 0.25], color="black", lw=1)
        ax.text(x, H + 0.55, f"{t:+.1f}" if t else "0", ha="center", va="top", fontsize=8.5)
    ax.text(W / 2, H + 1.2 - 0.25, "translation on the bottom row of the view", ha="center", va="top", fontsize=8.5)
    road_x = (0.75 + 1) / 2 * W
    ax.plot([road_x, road_x + 0.3], [H, H - 3.2], color="#7f7f7f", lw=9, alpha=0.55, solid_capstyle="butt")
    ax.plot([road_x], [H], marker="v", color="#8e44ad", markersize=10)
    ax.text(road_x - 0.45, H - 0.35, "road here: translation +0.75\n(road lies RIGHT: move right)", fontsize=8.5,
            color="#8e44ad", ha="right", va="bottom")

    ax = right
    ax.set_xlim(-3.3, 4.6)
    ax.set_ylim(-3.2, 4.1)
    ax.set_aspect("equal")
    ax.axis("off")
    o = (-3.0, -2.6)
    for d, name in (((2.0, 0), "x: east"), ((0, 2.0), "y: north")):
        ax.add_patch(FancyArrowPatch(o, (o[0] + d[0], o[1] + d[1]), arrowstyle="-|>", mutation_scale=12,
                                     color="black", lw=1.4))
        ax.text(o[0] + d[0] * 1.08, o[1] + d[1] * 1.08 + (0.1 if d[1] else -0.32), name, fontsize=9,
                ha="left" if d[0] else "center")
    ax.text(o[0] - 0.1, o[1] - 0.35, "z: up, ground z = 0", fontsize=8, color="#555555")

    c = (0.9, 0.7)
    yaw = math.radians(55)
    fwd = (math.cos(yaw), math.sin(yaw))
    rgt = (math.sin(yaw), -math.cos(yaw))
    ax.plot([c[0], c[0] + 3.2], [c[1], c[1]], color="#777777", ls="--", lw=1.1)
    ax.text(c[0] + 3.25, c[1], "east", fontsize=8, va="center", color="#555555")
    ax.add_patch(FancyArrowPatch(c, (c[0] + 2.6 * fwd[0], c[1] + 2.6 * fwd[1]), arrowstyle="-|>",
                                 mutation_scale=16, color="#c0392b", lw=2.2))
    ax.text(c[0] + 2.75 * fwd[0], c[1] + 2.75 * fwd[1] + 0.05, "forward_mps (+)", color="#c0392b", fontsize=9,
            ha="center", va="bottom")
    ax.add_patch(FancyArrowPatch(c, (c[0] + 1.7 * rgt[0], c[1] + 1.7 * rgt[1]), arrowstyle="-|>",
                                 mutation_scale=16, color="#1f4e79", lw=2.2))
    ax.text(c[0] + 1.85 * rgt[0], c[1] + 1.85 * rgt[1] - 0.05, "right_mps (+ = right)", color="#1f4e79", fontsize=9,
            ha="left", va="top")
    ax.add_patch(Arc(c, 2.2, 2.2, theta1=0, theta2=55, color="#555555", lw=1.2))
    ax.text(c[0] + 1.35, c[1] + 0.42, "yaw_rad\nCCW from east\n[-pi, pi)", fontsize=8.5, color="#333333")
    _arc_arrow(ax, c, 0.55, 95, 175, "#8e44ad", "yaw_rate_rps > 0\n= turn LEFT (CCW)", 140, text_r=2.9)
    ax.plot(*c, marker="o", color="black", markersize=5)
    return save_figure(fig, out)


def watchdog_timeline(out: Path) -> Path:
    """What the runtime sends as the camera, then the whole drone, go quiet (defaults)."""
    def x(t):  # the first second stretched: 0.3 s and 1 s must be readable beside 11 s
        return 4.0 * t if t <= 1.0 else 4.0 + 0.8 * (t - 1.0)

    fig = Figure(figsize=(11.5, 3.0))
    ax = fig.add_axes((0.03, 0.24, 0.95, 0.66))
    ax.set_xlim(-0.3, x(14.0) + 0.2)
    ax.set_ylim(-0.2, 2.5)
    ax.set_yticks([])
    for side in ("left", "right", "top"):
        ax.spines[side].set_visible(False)
    ticks = (0.0, 0.3, 1.0, 3.0, 6.0, 11.0, 14.0)
    ax.set_xticks([x(t) for t in ticks], [f"{t:g}" for t in ticks])
    ax.set_xlabel("seconds since the drone (camera and telemetry) went quiet; defaults, --failsafe-after 10")
    spans = ((0.0, 0.3, "#9ccc65", "fly"), (0.3, 1.0, "#ffe082", "hold: no fresh\nframe (300 ms)"),
             (1.0, 11.0, "#ffb74d", "hold: link silent (1 s), waiting 10 s for it to answer"),
             (11.0, 14.0, "#e57373", "return (or land):\nhanded to the autopilot"))
    for t0, t1, colour, text in spans:
        ax.add_patch(Rectangle((x(t0), 0.9), x(t1) - x(t0), 0.9, facecolor=colour, edgecolor="#555555"))
        ax.text((x(t0) + x(t1)) / 2, 1.35, text, ha="center", va="center", fontsize=8.5)
    for t, text in ((0.3, "stale_frame"), (1.0, "link_silent"), (11.0, "failsafe_return")):
        ax.plot([x(t), x(t)], [0.6, 2.0], color="#333333", lw=1)
        ax.text(x(t), 2.1, text, ha="center", fontsize=8, family="monospace")
    ax.text(0.0, 0.3, "The operator stop holds the drone at any moment, before all of these. Heard again before "
                      "11 s: back to fly. After the failsafe the runtime sends nothing more: the autopilot flies.",
            fontsize=8.5, color="#6a1b7a")
    return save_figure(fig, out)


def simulator_frame(observation_dir: Path, out: Path) -> Path:
    """Frame 0 of ``simulate observe`` footage: navigator box, the training crop above it, the flight view."""
    import csv

    import cv2

    from uavpatrol.geometry.conventions import angle_from_direction, column_from_translation
    from uavpatrol.geometry.view import flight_view, view_ahead_of_navigator
    from uavpatrol.video import read_frames

    _, bgr = next(iter(read_frames(observation_dir / "video.mp4")))
    with open(observation_dir / "truth.csv", newline="") as f:
        row = next(csv.DictReader(f))
    height, width = bgr.shape[:2]
    cx, cy = float(row["navigator_x"]), float(row["navigator_y"])
    bx, by, bw, bh = (float(row[k]) for k in ("box_x", "box_y", "box_w", "box_h"))
    direction, translation = float(row["direction"]), float(row["translation"])
    crop = view_ahead_of_navigator(width, height, cy, bh)
    flight = flight_view(width, height)

    fig = Figure(figsize=(9.6, 7.3))
    ax = fig.add_axes((0.0, 0.25, 1.0, 0.75))
    ax.imshow(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
    ax.set_xlim(0, width)
    ax.set_ylim(height, 0)
    ax.axis("off")
    ax.add_patch(Rectangle((crop.x0 + 1, crop.y0), crop.width - 3, crop.height, fill=False, edgecolor="#ffd600",
                           lw=2.2, ls="--"))
    label_box = dict(facecolor="#000000aa", edgecolor="none", pad=2)
    ax.text(8, crop.y0 + 18, "training crop: bottom edge one box height above the navigator", color="#ffd600",
            fontsize=10, weight="bold", bbox=label_box)
    ax.add_patch(Rectangle((flight.x0 + 1, flight.y0), flight.width - 3, flight.height - 2, fill=False,
                           edgecolor="#00e5ff", lw=2.0))
    ax.text(8, flight.y0 + flight.height - 14, "in flight the network sees this band, ahead of the drone (frame centre)",
            color="#00e5ff",
            fontsize=10, weight="bold", bbox=label_box)
    ax.add_patch(Rectangle((bx, by), bw, bh, fill=False, edgecolor="#ff1744", lw=2.0))
    a = float(angle_from_direction(direction))
    length = 150
    ax.add_patch(FancyArrowPatch((cx, cy), (cx - length * math.sin(a), cy - length * math.cos(a)), arrowstyle="-|>",
                                 mutation_scale=16, color="#ff1744", lw=2.0))
    ax.text(cx + 20, cy + 32, f"navigator box {bw:.0f}x{bh:.0f} px; label: direction {direction:+.3f}, "
                              f"translation {translation:+.3f}", color="white", fontsize=9.5,
            bbox=label_box)
    column = float(column_from_translation(translation, width))
    ax.plot([column], [crop.bottom_row], marker="v", color="#ff1744", markersize=10)

    zoom = fig.add_axes((0.76, 0.77, 0.22, 0.2))
    pad = int(3 * max(bw, bh))
    x0, y0 = int(max(0, cx - pad)), int(max(0, cy - pad))
    patch = bgr[y0:int(cy + pad), x0:int(cx + pad)]
    zoom.imshow(cv2.cvtColor(patch, cv2.COLOR_BGR2RGB), interpolation="nearest")
    zoom.add_patch(Rectangle((bx - x0, by - y0), bw, bh, fill=False, edgecolor="#ff1744", lw=1.5))
    zoom.set_xticks([])
    zoom.set_yticks([])
    zoom.set_title("navigator (zoomed)", fontsize=9, color="white", backgroundcolor="#00000099")

    strip = fig.add_axes((0.1, 0.015, 0.8, 0.2))
    view = cv2.resize(bgr[crop.y0:crop.y0 + crop.height], (400, 100), interpolation=cv2.INTER_AREA)
    strip.imshow(cv2.cvtColor(view, cv2.COLOR_BGR2RGB))
    strip.set_xticks([])
    strip.set_yticks([])
    strip.set_title("the saved training image (images/000000.png, 400x100)", fontsize=10)
    return save_figure(fig, out, dpi=90, colours=256)


def main(argv: list[str]) -> int:
    if argv[:1] == ["drawings"]:
        architecture(HERE / "architecture.png")
        conventions(HERE / "conventions.png")
        watchdog_timeline(HERE / "watchdog.png")
    elif argv[:1] == ["frame"] and len(argv) == 2:
        simulator_frame(Path(argv[1]), HERE / "simulator-frame.png")
    elif argv[:1] == ["png"] and len(argv) == 3:
        save_png(np.asarray(Image.open(argv[1]).convert("RGB")), Path(argv[2]))
    else:
        print(__doc__)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

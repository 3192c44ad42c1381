#!/usr/bin/python3
"""PNG plots of a urgr_eval report folder (urgr_eval runs this after writing the report):
  accuracy_vs_distance.png  success rate per metre (the paper's accuracy-against-distance figure) with
                            the per-bin accuracy as steps and the detection rate
  confusion.png             confusion matrix over all distances (row-normalised, counts printed)
  confusion_per_bin.png     one confusion matrix per distance bin
  latency.png               histogram of the per-frame total latency, with median and p95 per stage

  /usr/bin/python3 scripts/plot_report.py REPORT_DIR
Exit status: 0 done, 1 unreadable report, 3 matplotlib missing (urgr_eval says so)."""
import csv
import json
import os
import sys

try:
    import matplotlib

    matplotlib.use("Agg")  # files only: no display needed
    import matplotlib.pyplot as plt
except ImportError:
    print("plot_report: matplotlib is missing for /usr/bin/python3 (apt install python3-matplotlib)", file=sys.stderr)
    sys.exit(3)


def load(folder):
    path = os.path.join(folder, "report.json")
    try:
        with open(path, encoding="utf-8") as f:
            report = json.load(f)
    except (OSError, ValueError) as e:
        print("plot_report: cannot read %s: %s" % (path, e), file=sys.stderr)
        sys.exit(1)
    if report.get("format") != "urgr-eval-report":
        print("plot_report: %s is not a urgr_eval report" % path, file=sys.stderr)
        sys.exit(1)
    return report


def accuracy_vs_distance(report, out):
    metres = [m for m in report["per_metre"] if m["frames"] > 0]
    fig, ax = plt.subplots(figsize=(7, 4))
    if metres:
        centres = [m["low_m"] + 0.5 for m in metres]
        ax.plot(centres, [100 * m["accuracy"] for m in metres], "o-", color="tab:blue",
                label="success rate per metre")
        ax.plot(centres, [100 * m["detection_rate"] for m in metres], "s:", color="tab:gray", markersize=4,
                label="user detected")
    for b in report["per_bin"]:
        if b["accuracy"] is not None:
            ax.hlines(100 * b["accuracy"], b["low_m"], b["high_m"], colors="tab:orange", linewidth=2)
            ax.text((b["low_m"] + b["high_m"]) / 2, 100 * b["accuracy"] + 1.5, "n=%d" % b["frames"], ha="center",
                    fontsize=7, color="tab:orange")
    ax.plot([], [], color="tab:orange", linewidth=2, label="per distance bin")
    ax.set_xlabel("distance d from the camera (m)")
    ax.set_ylabel("success rate (%)")
    ax.set_ylim(0, 105)
    ax.set_xlim(0, max([b["high_m"] for b in report["per_bin"]] + [25]))
    overall = report["accuracy"]
    ax.set_title("Gesture recognition success rate vs distance" +
                 ("" if overall is None else " (overall %.1f%%)" % (100 * overall)))
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "accuracy_vs_distance.png"), dpi=120)
    plt.close(fig)


def draw_matrix(ax, matrix, classes, title):
    rows = [sum(r) for r in matrix]
    normalised = [[v / rows[i] if rows[i] else 0 for v in r] for i, r in enumerate(matrix)]
    ax.imshow(normalised, cmap="Blues", vmin=0, vmax=1)
    for i, row in enumerate(matrix):
        for j, count in enumerate(row):
            if count:
                ax.text(j, i, str(count), ha="center", va="center", fontsize=7,
                        color="white" if normalised[i][j] > 0.5 else "black")
    ax.set_xticks(range(len(classes)))
    ax.set_yticks(range(len(classes)))
    ax.set_xticklabels(classes, rotation=45, ha="right", fontsize=7)
    ax.set_yticklabels(classes, fontsize=7)
    ax.set_xlabel("predicted", fontsize=8)
    ax.set_ylabel("true", fontsize=8)
    ax.set_title(title, fontsize=9)


def confusion(report, out):
    classes = report["classes"]
    fig, ax = plt.subplots(figsize=(5, 4.5))
    draw_matrix(ax, report["confusion"], classes, "all distances (%d frames)" % report["frames"]["processed"])
    fig.tight_layout()
    fig.savefig(os.path.join(out, "confusion.png"), dpi=120)
    plt.close(fig)
    bins = report["per_bin"]
    columns = min(3, len(bins))
    rows = (len(bins) + columns - 1) // columns
    fig, axes = plt.subplots(rows, columns, figsize=(4.2 * columns, 4 * rows), squeeze=False)
    for k, ax in enumerate(axes.flat):
        if k < len(bins):
            draw_matrix(ax, bins[k]["confusion"], classes, "%s m (%d frames)" % (bins[k]["bin"], bins[k]["frames"]))
        else:
            ax.axis("off")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "confusion_per_bin.png"), dpi=100)
    plt.close(fig)


def latency(report, folder):
    totals = []
    path = os.path.join(folder, "frames.csv")
    if os.path.isfile(path):
        with open(path, newline="", encoding="utf-8") as f:
            totals = [float(row["total_ms"]) for row in csv.DictReader(f) if row.get("total_ms")]
    fig, ax = plt.subplots(figsize=(7, 4))
    if totals:
        ax.hist(totals, bins=min(50, max(5, len(totals) // 5)), color="tab:blue", alpha=0.8)
    stats = report.get("latency_ms", {})
    lines = ["%-8s median %7.1f  p95 %7.1f ms (%d)" % (stage, s["median"], s["p95"], s["count"])
             for stage, s in sorted(stats.items())]
    ax.text(0.98, 0.97, "\n".join(lines), transform=ax.transAxes, ha="right", va="top", fontsize=7,
            family="monospace", bbox=dict(facecolor="white", alpha=0.8, edgecolor="none"))
    if "total" in stats:
        ax.axvline(stats["total"]["median"], color="tab:green", linestyle="--", label="median")
        ax.axvline(stats["total"]["p95"], color="tab:red", linestyle="--", label="p95")
        ax.legend(loc="upper left", fontsize=8)
    ax.set_xlabel("recognizer time per frame (ms)")
    ax.set_ylabel("frames")
    ax.set_title("Latency per frame")
    fig.tight_layout()
    fig.savefig(os.path.join(folder, "latency.png"), dpi=120)
    plt.close(fig)


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    folder = sys.argv[1]
    report = load(folder)
    accuracy_vs_distance(report, folder)
    confusion(report, folder)
    latency(report, folder)
    print("plot_report: accuracy_vs_distance.png, confusion.png, confusion_per_bin.png, latency.png in %s" % folder)
    return 0


if __name__ == "__main__":
    sys.exit(main())

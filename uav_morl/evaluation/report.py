"""A front report as a table on the console and as a CSV file: how every evaluation is written down."""

import csv
from pathlib import Path

import numpy as np
from rich.table import Table

from uav_morl.evaluation.fronts import FrontReport


def metric_table(reports: list[FrontReport], title: str) -> Table:
    table = Table(title=title)
    for column in ("policy", "hypervolume", "EUM (paper)", "EU max-over-front", "sparsity", "front points",
                   "data at w=(1,0)", "battery at w=(0,1)"):
        table.add_column(column, justify="right")
    for r in reports:
        eum = f"{r.metrics['eum']:.4f}" if "eum" in r.metrics else "—"
        if r.weights is not None:
            data_end, battery_end = r.ends()
            data_w10, battery_w01 = f"{data_end:.1%}", f"{battery_end:.1f}"
        else:
            data_w10, battery_w01 = f"{r.returns[:, 0].max():.1%} (N=K)", f"{r.battery[0]:.1f} (N=0)"
        table.add_row(r.name, f"{r.metrics['hypervolume']:.4f}", eum, f"{r.metrics['eu_max']:.4f}",
                      f"{r.metrics['sparsity']:.5f}", f"{int(r.metrics['front_size'])}", data_w10, battery_w01)
    return table


def write_front_csv(path: Path, reports: list[FrontReport]) -> None:
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["policy", "w_data", "w_energy", "data_fraction", "battery_fraction", "data_units",
                         "battery_units", "arrived"])
        for r in reports:
            for i in range(len(r.returns)):
                w = r.weights[i] if r.weights is not None else (np.nan, np.nan)
                writer.writerow([r.name if r.weights is not None else f"{r.name} N={i}", f"{w[0]:.2f}",
                                 f"{w[1]:.2f}", f"{r.returns[i, 0]:.6f}", f"{-r.returns[i, 1]:.6f}",
                                 f"{r.data[i]:.2f}", f"{r.battery[i]:.2f}", f"{r.arrived[i]:.3f}"])

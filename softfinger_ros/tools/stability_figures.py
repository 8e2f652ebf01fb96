# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Watanabe's Figs. 7 and 8 (I_m and I_f against the stiffness k for each zeta) as PNG files.

python -m softfinger_ros.tools.stability_figures OUTPUT_DIR [--reading 180|120] [--points 10]
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from softfinger_ros.core.stability.paper_example import (EXPONENTS, SECOND_CONTACT_BALANCED,
                                                         STIFFNESS_RANGE, table_one_manipulability,
                                                         table_one_wrench_index)


def _label(zeta: float) -> str:
    names = {1.5: '1.5', 1.5 + 1 / 6: '1.5+1/6', 1.5 + 1 / 3: '1.5+1/3', 2.0: '2'}
    return 'zeta = ' + next((v for k, v in names.items() if abs(k - zeta) < 1e-12), f'{zeta:g}')


def write_figures(output_dir: str | Path, second_contact_deg: float = SECOND_CONTACT_BALANCED,
                  stiffness: np.ndarray = STIFFNESS_RANGE) -> tuple[Path, Path]:
    """
    Compute Figs. 7-8 over ``stiffness`` [N/m^zeta] and write them into ``output_dir``.

    The files are fig7_manipulability.png and fig8_generable_wrench.png; return their paths.
    """
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot as plt

    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    series = {
        'fig7_manipulability.png': ('I_m (eq. 21)', table_one_manipulability,
                                    'Fig. 7: softness effect on manipulability'),
        'fig8_generable_wrench.png': ('I_f (eq. 35) [N]',
                                      lambda k, z, r: table_one_wrench_index(k, z, r).index,
                                      'Fig. 8: softness effect on generable object wrench'),
    }
    paths = []
    for name, (ylabel, index, title) in series.items():
        fig, ax = plt.subplots(figsize=(5.5, 4.0))
        for zeta in EXPONENTS:
            ax.plot(stiffness, [index(k, zeta, second_contact_deg) for k in stiffness],
                    marker='o', markersize=3, label=_label(zeta))
        ax.set_xlabel('stiffness parameter k [N/m^zeta]')
        ax.set_ylabel(ylabel)
        ax.set_title(f'{title}\n(Table I, p_c2 at {second_contact_deg:g} deg)', fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        path = out / name
        fig.savefig(path, dpi=120)
        plt.close(fig)
        paths.append(path)
    return paths[0], paths[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('output_dir')
    parser.add_argument('--reading', type=float, default=SECOND_CONTACT_BALANCED,
                        help='angle of p_c2 [deg]: 180 (balanced, default) or 120 (as printed)')
    parser.add_argument('--points', type=int, default=len(STIFFNESS_RANGE))
    args = parser.parse_args()
    stiffness = np.linspace(STIFFNESS_RANGE[0], STIFFNESS_RANGE[-1], args.points)
    for path in write_figures(args.output_dir, args.reading, stiffness):
        print(path)


if __name__ == '__main__':
    main()

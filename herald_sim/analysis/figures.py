"""
Figures of one run drawn like Hua's (1996) result figures.

Panel A: heel, turning rate, speed and water on deck against time, and the track.
Panel B: the heeling moments of water, turning and the resultant (water + turning
+ restoring) as equivalent heel K' = K / (W GM) (MODEL.md §3.7).  Angles are drawn
as magnitudes in HOFE's sense (heel to port, turn to starboard positive).
"""

from pathlib import Path
from typing import List, Sequence

from herald_sim.analysis import paper_sense
from herald_sim.analysis.series import RunSeries
from matplotlib.figure import Figure

PANEL_TITLES = ('Heel', "Heeling moments as equivalent heel K'", 'Turning rate',
                'Speed', 'Water on G deck', 'Track')


def draw_run_figure(series: RunSeries, path: Path,
                    formats: Sequence[str] = ('png',)) -> List[Path]:
    """Draw the run's figure and save it as ``path`` with each suffix; return the files."""
    fig = Figure(figsize=(11, 11), layout='constrained')
    axes = fig.subplots(3, 2)
    ax_heel, ax_moment, ax_rate, ax_speed, ax_water, ax_track = axes.ravel()
    t = series.time_s
    heel_deg = paper_sense.heel_to_port_deg(series.heel_rad)
    ax_heel.plot(t, heel_deg, color='k')
    ax_heel.set_ylabel('heel to port [deg]')
    scale = series.restoring_scale_n_m
    water = paper_sense.equivalent_heel_deg(series.roll_water_n_m, scale)
    turning = paper_sense.equivalent_heel_deg(series.roll_turning_n_m, scale)
    resultant = water + turning + paper_sense.equivalent_heel_deg(series.roll_restoring_n_m,
                                                                  scale)
    ax_moment.plot(t, water, label='water on deck')
    ax_moment.plot(t, turning, label='turning')
    ax_moment.plot(t, resultant, label='resultant', color='k')
    ax_moment.plot(t, heel_deg, label='heel', color='0.6', linestyle='--')
    ax_moment.set_ylabel("K' [deg]")
    ax_moment.legend(loc='upper left')
    ax_rate.plot(t, paper_sense.turning_rate_to_starboard_deg_s(series.yaw_rate_rad_s),
                 color='k')
    ax_rate.set_ylabel('turning rate to starboard [deg/s]')
    ax_speed.plot(t, paper_sense.speed_kn(series.u_m_s, series.v_m_s), color='k')
    ax_speed.set_ylabel('speed V [kn]')
    ax_water.plot(t, paper_sense.water_t(series.water_kg), color='k')
    ax_water.set_ylabel('water [t]')
    for ax in (ax_heel, ax_moment, ax_rate, ax_speed, ax_water):
        ax.set_xlabel('time [s]')
        ax.set_xlim(0.0, max(float(t[-1]), 1.0))
        ax.grid(True, alpha=0.3)
    ax_track.plot(series.east_m, series.north_m, color='k')
    ax_track.plot(series.east_m[-1:], series.north_m[-1:], 'o', color='r')
    ax_track.set_xlabel('east [m]')
    ax_track.set_ylabel('north [m]')
    ax_track.set_aspect('equal', adjustable='datalim')
    ax_track.grid(True, alpha=0.3)
    for ax, title in zip(axes.ravel(), PANEL_TITLES):
        ax.set_title(title)
    fig.suptitle(f'{series.name}: Herald of Free Enterprise capsize model (Hua 1996)')
    written = []
    for fmt in formats:
        out = Path(path).with_suffix('.' + fmt)
        fig.savefig(out, dpi=110)
        written.append(out)
    return written

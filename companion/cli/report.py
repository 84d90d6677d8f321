"""`companion report LOG_DIR`: report.json and the flight figures from a flight log folder, or,
on a fleet's folder (``vehicle-<k>/`` logs, issue 18), every member's and ``fleet.json`` +
``fleet.png``."""

from __future__ import annotations

import argparse

from companion.evaluation.report import write_report


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("log_dir", metavar="LOG_DIR", help="a flight log folder written by `companion run`")
    parser.add_argument("--no-plots", action="store_true", help="write report.json only")


def summary_lines(report: dict) -> list[str]:
    """The human summary printed after a flight and by `companion report`."""

    def f(v, fmt):
        return "n/a" if v is None else format(v, fmt)

    score = report.get("surveillance_score") or {}
    tick = report.get("control_tick_us") or {}
    lat = report.get("pose_to_setpoint_latency_us") or {}
    gap = report.get("setpoint_gap") or {}
    gv, gw = gap.get("vehicle_s") or {}, gap.get("wall_s") or {}
    lines = [
        f"verdict: {report.get('verdict')}",
        f"end: {report.get('end_reason')}{'  error: ' + report['error'] if report.get('error') else ''}",
        f"landed: {report['landed']}  disarmed: {report['disarmed']}  failsafes: {len(report['failsafes'])}",
        f"tracking RMSE {f(report['tracking_rmse_m'], '.3f')} m, max {f(report['max_tracking_error_m'], '.3f')} m, "
        f"mean speed {f(report['mean_speed_mps'], '.2f')} m/s",
        f"surveillance score: trajectory {f(score.get('trajectory'), '.3f')}, waypoints {f(score.get('waypoints'), '.3f')}"
        f" ({report['waypoints']} waypoints)",
        f"flight {report['flight_time_s']:.1f} s, control tick p50 {f(tick.get('p50'), '.0f')} us p99 {f(tick.get('p99'), '.0f')} us, "
        f"pose->setpoint p99 {f(lat.get('p99'), '.0f')} us",
        f"setpoint gap (vehicle) p50 {f(gv.get('p50'), '.3f')} s p99.9 {f(gv.get('p99_9'), '.3f')} s "
        f"max {f(gv.get('max'), '.3f')} s ({f(gap.get('max_periods'), '.1f')} pose periods); "
        f"wall p99.9 {f(gw.get('p99_9'), '.3f')} s max {f(gw.get('max'), '.3f')} s",
    ]
    if score.get("expected_detected") is not None:
        lines.append(f"expected detected with {score.get('sensor')}: {score['expected_detected']:.3f} "
                     f"(the disc's trajectory score {f(score.get('trajectory'), '.3f')})")
    yaw = report.get("yaw_tracking") or {}
    if yaw.get("setpoint_span_deg"):
        lines.append(f"yaw: vehicle vs plan RMS {yaw['rms_deg']:.2f} deg, p95 {yaw['p95_deg']:.2f}, max {yaw['max_deg']:.2f} "
                     f"(plan turned {yaw['setpoint_span_deg']:.0f} deg)")
    if report.get("hover_source") or report.get("hover_thrust_final") is not None:
        lines.append(f"hover thrust final {f(report.get('hover_thrust_final'), '.3f')} (source: {report.get('hover_source') or 'n/a'})")
    for err in report.get("log_errors") or []:
        lines.append(f"log error: {err}")
    return lines


def fleet_lines(out: dict) -> list[str]:
    """The human summary of a fleet report (``companion.fleet.report``)."""

    def f(v, fmt):
        return "n/a" if v is None else format(v, fmt)

    fl = out["fleet"]
    lines = [f"fleet of {fl['members']}: score {f(fl.get('score'), '.3f')}, all pass: {fl['all_pass']}"]
    for phase in ("airborne", "surveying"):
        s = fl.get(phase) or {}
        lines.append(f"  {phase}: min horizontal {f(s.get('min_horizontal_m'), '.2f')} m (vertical there "
                     f"{f(s.get('vertical_at_min_horizontal_m'), '.2f')} m), min 3-D {f(s.get('min_3d_m'), '.2f')} m, "
                     f"samples with separation lost {s.get('separation_lost_samples')}")
    from companion.fleet.phase_tracks import phase_lines

    lines += ["  per phase (from the tlogs; both airborne; over_ground: one airborne):"] + phase_lines(fl)
    for k, v in out["vehicles"].items():
        lines.append(f"  vehicle {k}: {v['verdict']}, score {f(v['score'], '.3f')}, flight {f(v['flight_time_s'], '.1f')} s, "
                     f"RMSE {f(v['tracking_rmse_m'], '.3f')} m, failsafes {len(v['failsafes'] or [])}, "
                     f"fleet traffic {f(v['fleet_bytes_per_s'], '.0f')} B/s, merged {v['segments_merged']} segments")
    return lines


def main(args: argparse.Namespace) -> int:
    from companion.fleet.report import is_fleet_folder, write_fleet_report
    from companion.live.progress import steps
    from companion.logs.record import read_flight_log

    if is_fleet_folder(args.log_dir):
        for line in fleet_lines(write_fleet_report(args.log_dir, plots=not args.no_plots)):
            print(line)
        print(f"wrote {args.log_dir}/fleet.json")
        return 0
    with steps(f"report: reading {args.log_dir}", 2) as st:
        record = read_flight_log(args.log_dir)
        st.advance(description="report: metrics" + ("" if args.no_plots else " and figures"))
        report = write_report(args.log_dir, plots=not args.no_plots, record=record)
        st.advance()
    for line in summary_lines(report):
        print(line)
    print(f"wrote {args.log_dir}/report.json")
    return 0

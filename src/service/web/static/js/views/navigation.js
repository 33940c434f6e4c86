// The navigation's part of an evaluation (its `navigation_report`): the ZUPT test of every
// stop ((3.61)–(3.63)), the ride of every travel (ch. 8) and the position transfer head →
// foot. Field names carry the units (see src/pipeline/navigation_report.rs).

import { h, table } from '../dom.js';
import { metres, num, seconds } from '../format.js';

const direction = (d) => (d === 'descent' ? 'descent' : d === 'ascent' ? 'ascent' : '—');

/** Every stop with its ZUPT verdict; a failed one first in the eye. */
export function stopsTable(report) {
  const rows = (report.stops ?? []).map((s) => {
    const z = s.zupt_test;
    const [verdict, badge] = !z ? ['not tested', 'state-queued']
      : z.accepted ? ['accepted', 'state-succeeded'] : ['repeat the stop', 'state-failed'];
    return {
      cells: [s.stationary, seconds(s.start_s), seconds(s.end_s), s.clamped ? 'clamped' : 'hanging',
        s.run ? `${s.run} ${direction(s.arrived_by)}` : (s.stationary === 0 ? 'alignment' : '—'),
        z ? z.epochs : '—', z ? num(Math.max(...z.tau), 1) : '—', z ? num(z.tau_limit, 1) : '—',
        z ? num(z.max_residual_mps * 1000, 2) : '—',
        h('span', { class: `badge ${badge}`, 'data-testid': 'zupt-verdict' }, verdict), z?.reason ?? ''],
    };
  });
  return table({
    caption: `ZUPT test per stop (3.61)–(3.63): ${report.failed_stops ?? 0} failed`,
    testid: 'zupt-table',
    empty: 'The navigation has no stops.',
    columns: [
      { label: 'Stop', rowHeader: true, numeric: true }, { label: 'Start [s]', numeric: true },
      { label: 'End [s]', numeric: true }, { label: 'Kind' }, { label: 'Arrival of run', nowrap: true },
      { label: 'ZUPT epochs', numeric: true },
      { label: 'τ max', numeric: true, title: 'the largest τ of north, east, down (3.62)' },
      { label: 'τ limit', numeric: true, title: 'the (1 − α) quantile of χ²(n − 3)' },
      { label: 'Max residual [mm/s]', numeric: true }, { label: 'Verdict', key: 'verdict' },
      { label: 'Reason', wide: true },
    ],
    rows,
  });
}

/** Every travel's ride with its run: maxima with their depths and the limits exceeded. */
export function ridesTable(report) {
  const limits = report.ride_limits ?? {};
  const rows = (report.rides ?? []).map((r) => ({
    cells: [r.run ? `${r.run} ${direction(r.direction)}` : '—', seconds(r.depart_s), seconds(r.arrive_s),
      num(r.max_speed?.value, 2), num(r.max_speed?.depth_m, 1), num(r.max_acceleration?.value, 2),
      num(r.max_acceleration?.depth_m, 1), num(r.max_jerk?.value, 2),
      (r.exceedances ?? []).map((e) => `${e.limit}: ${num(e.depth_from_m, 0)}–${num(e.depth_to_m, 0)} m`).join('; ') || 'none'],
  }));
  return table({
    caption: `Rides (ch. 8): limits ${num(limits.people_speed_mps, 1)} m/s people, ${num(limits.goods_speed_mps, 1)} m/s goods`,
    testid: 'rides-table',
    empty: 'The navigation delivered no travel.',
    columns: [
      { label: 'Run', rowHeader: true, nowrap: true }, { label: 'Depart [s]', numeric: true },
      { label: 'Arrive [s]', numeric: true }, { label: 'Max speed [m/s]', numeric: true },
      { label: 'at depth [m]', numeric: true }, { label: 'Max acceleration [m/s²]', numeric: true },
      { label: 'at depth [m]', numeric: true }, { label: 'Max jerk [m/s³]', numeric: true },
      { label: 'Over the limits', wide: true },
    ],
    rows,
  });
}

/** The foot per run and as the mean: displacement from the alignment, the foot station
 * as transferred beside the net's, and the difference. */
export function positionTransferTable(report) {
  const transfer = report.position_transfer ?? {};
  const row = (label, d, sd, t) => ({
    cells: [label, metres(d?.[0]), metres(d?.[1]), metres(d?.[2]),
      `${metres(sd?.[0])} / ${metres(sd?.[1])} / ${metres(sd?.[2])}`,
      metres(t?.en_m?.[0]), metres(t?.en_m?.[1]), metres(t?.h_m),
      t?.sd_en_m ? `${metres(t.sd_en_m[0])} / ${metres(t.sd_en_m[1])} / ${metres(t.sd_h_m)}` : '—',
      t ? `${metres(t.net_en_m?.[0])} / ${metres(t.net_en_m?.[1])} / ${metres(t.net_h_m)}` : '—',
      metres(t?.difference_en_m?.[0]), metres(t?.difference_en_m?.[1]), metres(t?.difference_h_m)],
  });
  const rows = (transfer.foot_stops ?? []).map((f) => row(f.run ? `run ${f.run}` : `stop ${f.stationary}`,
    f.displacement_m, f.sd_m, f.transferred));
  const mean = transfer.mean;
  if (mean) {
    const sd = mean.formal_sd_of_mean_m.map((s, k) => Math.max(s, mean.sd_of_mean_m?.[k] ?? 0));
    rows.push({ ...row('mean', mean.displacement_m, sd, transfer.net?.transferred), class: 'emphasis' });
  }
  return h('div', {},
    table({
      caption: 'Position transfer head → foot: displacement from the alignment, the foot station as transferred and the net’s',
      testid: 'position-transfer-table',
      empty: 'No foot stop (deeper than 10 m) in the navigation.',
      columns: [
        { label: 'Foot', rowHeader: true, nowrap: true }, { label: 'North [m]', numeric: true },
        { label: 'East [m]', numeric: true }, { label: 'Down [m]', numeric: true },
        { label: 'σ N / E / D [m]', numeric: true, nowrap: true },
        { label: 'Foot E [m]', numeric: true }, { label: 'Foot N [m]', numeric: true }, { label: 'Foot H [m]', numeric: true },
        { label: 'σ E / N / H [m]', numeric: true, nowrap: true },
        { label: 'Net E / N / H [m]', numeric: true, nowrap: true },
        { label: 'ΔE [m]', numeric: true, title: 'transferred − net' }, { label: 'ΔN [m]', numeric: true },
        { label: 'ΔH [m]', numeric: true },
      ],
      rows,
    }),
    transfer.notes?.length ? h('ul', { class: 'footnotes' }, transfer.notes.map((n) => h('li', {}, n))) : null);
}

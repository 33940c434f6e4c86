// The evaluation's tables, each from one part of the survey library's result (field
// names carry the units; see src/survey/evaluation.rs). Column headers name the unit in
// brackets; angles are gon unless marked.

import { h, table } from '../dom.js';
import { gon, gonOfDeg, metres, mgon, num, reflector, seconds, selection } from '../format.js';

const SELECTIONS = ['screened', 'all_runs'];

/**
 * Footnotes for long, repeated texts (where a value comes from): a cell shows `[n]`, the
 * texts are listed once under the table. Short texts stay in the cell.
 */
function footnotes() {
  const texts = [];
  return {
    ref(text) {
      if (!text || text.length <= 24) return text ?? '—';
      let i = texts.indexOf(text);
      if (i < 0) i = texts.push(text) - 1;
      return h('span', { class: 'ref', title: text }, `[${i + 1}]`);
    },
    list() {
      return texts.length
        ? h('ol', { class: 'footnotes' }, texts.map((t) => h('li', {}, t)))
        : null;
    },
  };
}

/** A table followed by its footnotes. */
function withNotes(notes, tableElement) {
  return h('div', {}, tableElement, notes.list());
}

/** ΔΨ per reflector and combined, per selection (seed Table 7.5). */
export function deltaPsiTable(evaluation) {
  const notes = footnotes();
  const rows = SELECTIONS.flatMap((sel) => (evaluation[sel]?.delta_psi ?? []).map((d) => ({
    class: d.reflector === 'combined' ? 'emphasis' : null,
    cells: [selection(sel), reflector(d.reflector), d.runs, gon(d.delta_psi_gon), mgon(d.sd_mgon),
      mgon(d.sd_mean_mgon), mgon(d.sd_mean_if_independent_mgon), mgon(d.mean_deviation_mgon), notes.ref(d.source)],
  })));
  return withNotes(notes, table({
    caption: 'ΔΨ, the bearing difference head → foot through the IMU (Table 7.5)',
    testid: 'delta-psi-table',
    empty: 'No run has angles, so there is no ΔΨ.',
    columns: [
      { label: 'Selection', rowHeader: true, nowrap: true }, { label: 'Reflector', nowrap: true }, { label: 'Runs', numeric: true },
      { label: 'ΔΨ [gon]', numeric: true },
      { label: 'σ one run [mgon]', numeric: true, title: 'standard deviation of one run’s ΔΨ (6.25)' },
      { label: 'σ mean [mgon]', numeric: true, title: 'standard deviation of the mean (6.26)' },
      { label: 'σ mean, reflectors independent [mgon]', numeric: true, title: 'the seed’s convention for the combined value' },
      { label: 'Mean deviation from net [mgon]', numeric: true },
      { label: 'From' },
    ],
    rows,
  }));
}

/** t_u and its deviation from the net per pair of far targets (Tables 7.7, 7.10). */
export function footBearingsTable(evaluation) {
  const rows = SELECTIONS.flatMap((sel) => (evaluation[sel]?.foot_bearings ?? []).map((b) => ({
    class: b.reflector === 'combined' ? 'emphasis' : null,
    cells: [selection(sel), reflector(b.reflector), b.head_far_target, b.foot_far_target,
      gon(b.anchor_bearing_gon), gon(b.delta_psi_gon), gon(b.beta_foot_gon), gon(b.bearing_gon),
      gon(b.net_bearing_gon), mgon(b.deviation_mgon), mgon(b.sd_mgon)],
  })));
  return table({
    caption: 't_u = t_o + ΔΨ − β_u (7.3) and its deviation from the net bearing',
    testid: 'foot-bearings-table',
    empty: 'No t_u: no run was used.',
    columns: [
      { label: 'Selection', rowHeader: true, nowrap: true }, { label: 'Reflector', nowrap: true },
      { label: 'Head far target' }, { label: 'Foot far target' },
      { label: 't_o [gon]', numeric: true, title: 't_FZ,o + β_o: bearing of the line to the anchor mirror' },
      { label: 'ΔΨ [gon]', numeric: true }, { label: 'β_u [gon]', numeric: true },
      { label: 't_u [gon]', numeric: true }, { label: 'Net bearing [gon]', numeric: true },
      { label: 'Deviation [mgon]', numeric: true }, { label: 'σ t_u [mgon]', numeric: true },
    ],
    rows,
  });
}

function used(run) {
  if (run.in_screened) return h('span', { class: 'badge state-succeeded' }, 'screened');
  if (run.in_all_runs) return h('span', { class: 'badge state-queued' }, 'all runs only');
  return h('span', { class: 'badge state-failed' }, 'excluded');
}

/**
 * One row per run and reflector (a run without per-run angles gets one row). The columns
 * a surveyor reads first, Ψ and ΔΨ, come right after the run and its reflector, so they
 * are in view without scrolling the table; the readings and the travels follow.
 */
export function runsTable(evaluation) {
  const notes = footnotes();
  const rows = [];
  for (const run of evaluation.runs ?? []) {
    const reflectors = run.reflectors?.length ? run.reflectors : [null];
    const muted = run.in_screened ? null : 'muted';
    reflectors.forEach((r, i) => {
      const first = i === 0;
      rows.push({
        class: [muted, first ? 'run-start' : null].filter(Boolean).join(' ') || null,
        cells: [
          first ? String(run.number) : '', first ? used(run) : '',
          r ? reflector(r.reflector) : '—',
          gon(r?.psi_gon), mgon(r?.psi_sd_mgon), gon(r?.delta_psi_gon),
          first && run.delta_psi_gon !== undefined ? gon(run.delta_psi_gon) : '',
          gon(r?.alpha_head_before_gon), gon(r?.alpha_head_after_gon), mgon(r?.reseat_correction_mgon),
          gon(r?.alpha_foot_gon),
          first ? seconds(run.descent?.duration_s) : '', first ? gon(gonOfDeg(run.descent?.heading_change_deg)) : '',
          first ? seconds(run.ascent?.duration_s) : '', first ? gon(gonOfDeg(run.ascent?.heading_change_deg)) : '',
          first ? notes.ref(run.angles_source) : '',
        ],
      });
    });
  }
  return withNotes(notes, table({
    caption: 'Runs: Ψ and ΔΨ per reflector (7.2), (7.4), the readings, and the travels',
    testid: 'runs-table',
    empty: 'The protocol has no runs.',
    columns: [
      { label: 'Run', rowHeader: true }, { label: 'Used' },
      { label: 'Reflector', nowrap: true },
      { label: 'Ψ [gon]', numeric: true, key: 'psi' }, { label: 'σ Ψ [mgon]', numeric: true },
      { label: 'ΔΨ [gon]', numeric: true, key: 'delta-psi' },
      { label: 'ΔΨ of the run [gon]', numeric: true, title: 'averaged over its reflectors', key: 'delta-psi-run' },
      { label: 'α_o before [gon]', numeric: true }, { label: 'α_o after [gon]', numeric: true },
      { label: 'Re-seat corr. [mgon]', numeric: true }, { label: 'α_u [gon]', numeric: true },
      { label: 'Descent [s]', numeric: true, title: 'duration of the descent' },
      { label: 'Descent Δheading [gon]', numeric: true, title: 'heading change after − before, clockwise' },
      { label: 'Ascent [s]', numeric: true },
      { label: 'Ascent Δheading [gon]', numeric: true, title: 'heading change after − before, clockwise' },
      { label: 'Angles from' },
    ],
    rows,
  }));
}

/** An exclusion in words, with its numbers and their units. */
export function exclusionText(e) {
  switch (e.kind) {
    case 'protocol':
      return `Protocol (${(e.category ?? 'other').replaceAll('_', ' ')}): ${e.reason}`;
    case 'travel_too_long':
      return `The ${e.travel} took ${seconds(e.duration_s)} s, longer than the limit of ${seconds(e.limit_s)} s.`;
    case 'outlier':
      return `Outlier: |t| = ${num(e.statistic, 2)} exceeds the critical value ${num(e.critical_value, 2)} `
        + `(${e.degrees_of_freedom} degrees of freedom); ΔΨ = ${gon(e.delta_psi_gon)} gon against `
        + `${gon(e.mean_of_others_gon)} gon for the other runs.`;
    default:
      return JSON.stringify(e);
  }
}

export function exclusionsTable(evaluation) {
  const rows = (evaluation.runs ?? []).flatMap((run) => (run.exclusions ?? []).map((e) => ({
    cells: [String(run.number), e.kind.replaceAll('_', ' '), exclusionText(e)],
  })));
  return table({
    caption: 'Runs left out of the screened result, with every reason',
    testid: 'exclusions-table',
    empty: 'No run is excluded.',
    columns: [{ label: 'Run', rowHeader: true }, { label: 'Reason', nowrap: true }, { label: 'Detail', wide: true }],
    rows,
  });
}

export function farTargetsTable(evaluation) {
  const notes = footnotes();
  const rows = ['head', 'foot'].flatMap((end) => (evaluation[end]?.far_targets ?? []).map((t) => ({
    cells: [end, evaluation[end].station, t.point, gon(t.bearing_gon), metres(t.distance_m),
      gon(t.beta_gon), mgon(t.beta_sd_mgon), t.beta_sets ?? '—', gon(t.anchor_bearing_gon), notes.ref(t.beta_source)],
  })));
  return withNotes(notes, table({
    caption: 'Far targets: grid bearings from the net and β (Tables 7.4, 7.9)',
    testid: 'far-targets-table',
    columns: [
      { label: 'End', rowHeader: true }, { label: 'Station' }, { label: 'Far target' },
      { label: 'Bearing [gon]', numeric: true }, { label: 'Distance [m]', numeric: true },
      { label: 'β [gon]', numeric: true }, { label: 'σ β [mgon]', numeric: true },
      { label: 'Sets', numeric: true }, { label: 't anchor [gon]', numeric: true },
      { label: 'β from' },
    ],
    rows,
  }));
}

export function outlierTable(evaluation) {
  const test = evaluation.screening?.outlier_test;
  if (!test) return null;
  const rounds = table({
    caption: 'Outlier test rounds',
    empty: test.not_applied ? `Not applied: ${test.not_applied}` : 'No rounds.',
    columns: [
      { label: 'Round', numeric: true }, { label: 'Runs tested' }, { label: 'Worst run', numeric: true },
      { label: '|t|', numeric: true }, { label: 'Critical value', numeric: true },
      { label: 'Degrees of freedom', numeric: true }, { label: 'Rejected' },
    ],
    rows: test.rounds.map((r, i) => ({
      cells: [i + 1, r.runs.join(', '), r.worst_run, num(r.statistic, 3), num(r.critical_value, 3),
        r.degrees_of_freedom, r.rejected ? 'yes' : 'no'],
    })),
  });
  const limit = evaluation.screening.max_travel_duration_s;
  return h('div', {},
    h('p', { class: 'hint' },
      limit !== undefined && limit !== null ? `Travels longer than ${seconds(limit)} s are excluded. ` : '',
      `Outlier test: ${test.method}; α = ${test.params.significance}, at least ${test.params.min_runs} runs.`),
    rounds);
}

/** The two error budgets, (7.1) and (7.7), term by term. */
export function budgetsTable(evaluation) {
  const terms = (name, budget) => Object.entries(budget?.terms ?? {}).map(([key, value]) => ({
    cells: [name, key.replace(/_mgon$/, '').replaceAll('_', ' '), mgon(value)],
  }));
  const rows = [
    ...terms('gyro (7.1)', evaluation.gyro_budget),
    { class: 'emphasis', cells: ['gyro (7.1)', 'total σ', mgon(evaluation.gyro_budget?.total_mgon)] },
    ...terms('INS (7.7)', evaluation.ins_budget),
    { class: 'emphasis', cells: ['INS (7.7)', 'total σ', mgon(evaluation.ins_budget?.total_mgon)] },
  ];
  return table({
    caption: 'Error budgets',
    columns: [{ label: 'Budget', rowHeader: true }, { label: 'Term' }, { label: 'σ [mgon]', numeric: true }],
    rows,
  });
}

export function comparisonTable(c) {
  if (!c) return null;
  return table({
    caption: 'INS against gyro: Welch test (7.8)–(7.13)',
    columns: [{ label: 'Quantity', rowHeader: true }, { label: 'Value', numeric: true }, { label: 'Unit' }],
    rows: [
      ['μ gyro', mgon(c.gyro_mean_mgon), 'mgon'], ['σ gyro', mgon(c.gyro_sd_mgon), 'mgon'],
      ['μ INS', mgon(c.ins_mean_mgon), 'mgon'], ['σ INS', mgon(c.ins_sd_mgon), 'mgon'],
      ['D = μ INS − μ gyro', mgon(c.difference_mgon), 'mgon'],
      ['σ D', mgon(c.sd_difference_mgon), 'mgon'],
      ['degrees of freedom f (used)', `${num(c.degrees_of_freedom, 2)} (${c.degrees_of_freedom_used})`, '—'],
      ['T = D / σ D', num(c.t_statistic, 3), '—'],
      [`t(1 − α, f), α = ${c.significance}`, num(c.t_quantile, 3), '—'],
      ['significant correction', c.significant ? 'yes' : 'no', '—'],
    ].map((cells) => ({ cells })),
  });
}

/** What changed against the superseded evaluation (service reports/changes.rs). */
export function changesTables(changes) {
  if (!changes) return null;
  const flags = [
    ['protocol', changes.protocol_changed], ['heading input', changes.heading_input_changed],
    ['parameters', changes.parameters_changed], ['software version', changes.software_version_changed],
  ];
  const changedInputs = flags.filter(([, v]) => v).map(([k]) => k);
  return h('div', { 'data-testid': 'changes' },
    h('p', {},
      `Net version ${changes.from_net_version_name} → ${changes.to_net_version_name}. `,
      changedInputs.length ? `Also changed: ${changedInputs.join(', ')}.` : 'No other input changed.'),
    table({
      caption: 'Mean deviation from the net, per selection',
      columns: [{ label: 'Selection', rowHeader: true }, { label: 'Before [mgon]', numeric: true },
        { label: 'Now [mgon]', numeric: true }, { label: 'Change [mgon]', numeric: true }],
      rows: (changes.mean_deviations ?? []).map((m) => ({
        cells: [selection(m.selection), mgon(m.from_mgon), mgon(m.to_mgon), mgon(m.change_mgon)],
      })),
    }),
    table({
      caption: 'Far-target bearings from the net',
      empty: 'The far targets’ bearings did not change.',
      columns: [{ label: 'End', rowHeader: true }, { label: 'Station' }, { label: 'Far target' },
        { label: 'Before [gon]', numeric: true }, { label: 'Now [gon]', numeric: true },
        { label: 'Change [mgon]', numeric: true }],
      rows: (changes.far_target_bearings ?? []).map((c) => ({
        cells: [c.end, c.station, c.point, gon(c.from_bearing_gon), gon(c.to_bearing_gon), mgon(c.change_mgon)],
      })),
    }),
    table({
      caption: 't_u per pair of far targets',
      testid: 'changes-foot-bearings',
      columns: [{ label: 'Selection', rowHeader: true, nowrap: true }, { label: 'Reflector', nowrap: true },
        { label: 'Head far target' }, { label: 'Foot far target' },
        { label: 't_u before [gon]', numeric: true }, { label: 't_u now [gon]', numeric: true },
        { label: 'Δt_u [mgon]', numeric: true }, { label: 'Deviation before [mgon]', numeric: true },
        { label: 'Deviation now [mgon]', numeric: true }, { label: 'Δ deviation [mgon]', numeric: true }],
      rows: (changes.foot_bearings ?? []).map((c) => ({
        cells: [selection(c.selection), reflector(c.reflector), c.head_far_target, c.foot_far_target,
          gon(c.from_t_u_gon), gon(c.to_t_u_gon), mgon(c.delta_t_u_mgon),
          mgon(c.from_deviation_mgon), mgon(c.to_deviation_mgon), mgon(c.delta_deviation_mgon)],
      })),
    }));
}

// One evaluation: key figures, the tables of the result, exclusions, plots, the change
// against the evaluation it supersedes, its provenance, and downloads as JSON and CSV.

import { api, apiAll, download } from '../api.js';
import { h, replace, table } from '../dom.js';
import { gon, mgon, short, shortId, when } from '../format.js';
import { triggerText } from './campaign.js';
import { positionTransferTable, ridesTable, stopsTable } from './navigation.js';
import { plotsSection } from './plots.js';
import { showProblem } from './problem.js';
import {
  budgetsTable, changesTables, comparisonTable, deltaPsiTable, exclusionsTable, farTargetsTable,
  footBearingsTable, outlierTable, runsTable,
} from './tables.js';

const CSV_TABLES = [
  ['summary', 'Summary CSV'], ['runs', 'Runs CSV'], ['changes', 'Changes CSV'], ['provenance', 'Provenance CSV'],
];
// The navigation's part of the report, when the headings came from a navigation.
const NAVIGATION_REPORT_TABLES = [
  ['stops', 'ZUPT test CSV'], ['rides', 'Rides CSV'], ['position_transfer', 'Position transfer CSV'],
];

export function evaluationView(container, evaluationId) {
  const crumb = h('span', {}, '…');
  const campaignCrumb = h('a', { href: '#/' }, 'Campaign');
  const body = h('div', { class: 'loading' }, 'Loading evaluation …');
  container.append(
    h('nav', { class: 'crumbs', 'aria-label': 'Breadcrumb' },
      h('a', { href: '#/' }, 'Campaigns'), ' / ', campaignCrumb, ' / ', crumb),
    body);
  let plots = null;

  (async () => {
    try {
      const evaluation = await api(`/api/v1/evaluations/${evaluationId}`);
      const [campaign, files, versions, siblings] = await Promise.all([
        api(`/api/v1/campaigns/${evaluation.campaign_id}`).catch(() => null),
        apiAll(`/api/v1/campaigns/${evaluation.campaign_id}/files`).catch(() => []),
        apiAll('/api/v1/nets').catch(() => []),
        apiAll(`/api/v1/campaigns/${evaluation.campaign_id}/evaluations`).catch(() => []),
      ]);
      const names = {
        files: new Map(files.map((f) => [f.id, f])),
        versions: new Map(versions.map((v) => [v.id, v])),
        evaluations: new Map(siblings.map((e) => [e.id, e])),
      };
      campaignCrumb.href = `#/campaigns/${evaluation.campaign_id}`;
      campaignCrumb.textContent = campaign?.name ?? 'Campaign';
      crumb.textContent = `Evaluation ${evaluation.sequence}`;
      document.title = `${campaign?.name ?? 'Campaign'}, evaluation ${evaluation.sequence} · bearing-transfer`;
      plots = plotsSection(evaluationId);
      body.className = '';
      replace(body, ...render(evaluation, campaign, names, plots.element));
    } catch (error) {
      body.className = '';
      showProblem(body, error, 'The evaluation cannot be loaded');
    }
  })();

  return () => plots?.revoke();
}

function downloads(evaluation) {
  const errors = h('div', { 'aria-live': 'polite' });
  const button = (label, testid, run) => {
    const b = h('button', { type: 'button', class: 'secondary small', 'data-testid': testid }, label);
    b.addEventListener('click', async () => {
      b.disabled = true;
      showProblem(errors, null);
      try { await run(); } catch (error) { showProblem(errors, error, 'The download failed'); }
      b.disabled = false;
    });
    return b;
  };
  const id = evaluation.id;
  return h('div', { class: 'downloads' },
    h('div', { class: 'actions' },
      button('JSON', 'download-json', () => download(`/api/v1/evaluations/${id}`, 'application/json', `evaluation-${id}.json`)),
      CSV_TABLES.concat(evaluation.navigation_report ? NAVIGATION_REPORT_TABLES : [])
        .filter(([t]) => t !== 'changes' || evaluation.changes).map(([t, label]) => button(label, `download-csv-${t}`,
        () => download(`/api/v1/evaluations/${id}.csv?table=${t}`, 'text/csv', `evaluation-${id}-${t}.csv`))),
      navigationDownloads(evaluation.provenance?.navigation?.navigation_id, button)),
    errors);
}

// The navigation behind the headings, when this service computed them from a recording.
const NAVIGATION_TABLES = [['travels', 'Travels CSV'], ['stationary', 'Stops CSV'], ['series', '1 Hz series CSV']];

function navigationDownloads(navigationId, button) {
  if (!navigationId) return [];
  const n = encodeURIComponent(navigationId);
  return [
    button('Navigation JSON', 'download-navigation-json',
      () => download(`/api/v1/navigations/${n}`, 'application/json', `navigation-${navigationId}.json`)),
    ...NAVIGATION_TABLES.map(([t, label]) => button(label, `download-navigation-${t}`,
      () => download(`/api/v1/navigations/${n}.csv?table=${t}`, 'text/csv', `navigation-${navigationId}-${t}.csv`))),
  ];
}

function keyFigures(evaluation) {
  const result = evaluation.result;
  const combined = result.screened?.delta_psi?.find((d) => d.reflector === 'combined');
  const used = result.screened?.runs?.length ?? 0;
  const total = result.runs?.length ?? 0;
  const figure = (label, value, unit, testid) => h('div', { class: 'figure', 'data-testid': testid },
    h('div', { class: 'figure-label' }, label),
    h('div', { class: 'figure-value num' }, value, unit ? h('span', { class: 'unit' }, ` ${unit}`) : null));
  return h('div', { class: 'figures' },
    figure('Mean deviation of t_u from the net, screened', mgon(evaluation.screened_mean_deviation_mgon), 'mgon', 'key-deviation'),
    figure('ΔΨ combined, screened', gon(combined?.delta_psi_gon), 'gon'),
    figure('σ of the mean ΔΨ', mgon(combined?.sd_mean_mgon), 'mgon'),
    figure('Runs used (screened of all)', `${used} of ${total}`, null, 'key-runs'),
    figure('σ budget INS (7.7)', mgon(result.ins_budget?.total_mgon), 'mgon'));
}

/** t_u with the combined ΔΨ of the screened runs: the numbers a surveyor takes away, as
 * cards that stay readable on a phone. */
function headlineBearings(result) {
  const bearings = (result.screened?.foot_bearings ?? []).filter((b) => b.reflector === 'combined');
  if (!bearings.length) {
    return h('p', { class: 'empty', 'data-testid': 'headline-bearings' }, 'No t_u: no run passed the screening.');
  }
  const fact = (label, value, testid) => [h('dt', {}, label), h('dd', { class: 'num', 'data-testid': testid }, value)];
  return h('div', { class: 'bearings', 'data-testid': 'headline-bearings' },
    bearings.map((b) => h('div', { class: 'figure bearing-card' },
      h('div', { class: 'figure-label' },
        `t_u ${result.foot?.station ?? ''} → ${b.foot_far_target}`,
        h('span', { class: 'sub' }, ` · via head far target ${b.head_far_target}, both reflectors, screened runs`)),
      h('div', { class: 'figure-value num', 'data-testid': 'headline-t-u' },
        gon(b.bearing_gon), h('span', { class: 'unit' }, ' gon')),
      h('dl', { class: 'mini' },
        fact('net bearing [gon]', gon(b.net_bearing_gon)),
        fact('deviation [mgon]', mgon(b.deviation_mgon), 'headline-deviation'),
        fact('σ t_u [mgon]', mgon(b.sd_mgon))))));
}

function fileRef(files, id, sha256) {
  const f = files.get(id);
  return h('span', {}, f?.filename ?? (id ? `file ${shortId(id)}` : '—'),
    sha256 ? [' · sha-256 ', h('code', { title: sha256 }, short(sha256, 16))] : null);
}

/** A net version by its name (and revision), the distinguishing tail of its id beside. */
function versionRef(versions, id, fallbackName) {
  const v = versions.get(id);
  const name = v ? `${v.name} (revision ${v.revision})` : (fallbackName ?? 'net version');
  return [name, ' ', h('code', { title: id }, shortId(id))];
}

/** An evaluation of the same campaign by its number. */
function evaluationRef(evaluations, id) {
  const e = evaluations.get(id);
  return h('a', { href: `#/evaluations/${id}` }, e ? `evaluation No. ${e.sequence}` : 'evaluation', ' ',
    h('code', { title: id }, shortId(id)));
}

function flatten(value, prefix = '') {
  if (value && typeof value === 'object' && !Array.isArray(value)) {
    return Object.entries(value).flatMap(([k, v]) => flatten(v, prefix ? `${prefix}.${k}` : k));
  }
  return [[prefix, Array.isArray(value) ? value.join(', ') : String(value)]];
}

function provenance(evaluation, { files, versions, evaluations }) {
  const p = evaluation.provenance;
  const heading = p.heading;
  const trigger = p.trigger;
  const triggerDetail = trigger?.kind === 'net_revision'
    ? ['publication of net version ', versionRef(versions, trigger.net_version_id),
      ', which superseded ', versionRef(versions, trigger.supersedes_net_version_id)]
    : triggerText(trigger);
  return h('div', { 'data-testid': 'provenance' },
    h('dl', { class: 'facts' },
      h('dt', {}, 'Net version'), h('dd', { 'data-testid': 'provenance-net' }, versionRef(versions, p.net_version_id, p.net_version_name)),
      h('dt', {}, 'Protocol'), h('dd', {}, fileRef(files, p.protocol_file_id, p.protocol_sha256)),
      p.set_measurement_files?.length ? [
        h('dt', {}, 'Set measurements (GSI)'),
        h('dd', {}, h('ul', { class: 'plain' }, p.set_measurement_files.map((s) => h('li', {},
          `${s.set_measurement_id}: `, fileRef(files, s.file_id, s.sha256))))),
      ] : null,
      h('dt', {}, 'Heading input'), h('dd', {}, heading.source.replaceAll('_', ' '), ' · ',
        heading.file_id ? fileRef(files, heading.file_id, heading.sha256)
          : ['sha-256 ', h('code', { title: heading.sha256 }, short(heading.sha256, 16))]),
      h('dt', {}, 'Software version'), h('dd', { 'data-testid': 'provenance-software' }, h('code', {}, p.software_version)),
      h('dt', {}, 'Trigger'), h('dd', {}, triggerDetail),
      h('dt', {}, 'Computed'), h('dd', {}, when(evaluation.created_at), ' by job ', h('code', { title: evaluation.job_id }, shortId(evaluation.job_id))),
      h('dt', {}, 'Supersedes'), h('dd', {}, p.supersedes_evaluation_id
        ? evaluationRef(evaluations, p.supersedes_evaluation_id)
        : 'nothing: the campaign’s first evaluation'),
      h('dt', {}, 'Superseded by'), h('dd', {}, evaluation.superseded_by_id
        ? evaluationRef(evaluations, evaluation.superseded_by_id)
        : 'nothing: this is the current evaluation')),
    h('details', {},
      h('summary', {}, 'Parameters'),
      table({
        caption: 'Evaluation parameters (units in the names)',
        columns: [{ label: 'Parameter', rowHeader: true }, { label: 'Value' }],
        rows: flatten(p.parameters ?? {}).map(([k, v]) => ({ cells: [k, v] })),
      })));
}

function section(title, testid, ...content) {
  return h('section', { class: 'card', 'data-testid': testid }, h('h2', {}, title), ...content);
}

function plotsCard(plotsElement) {
  return h('section', { class: 'card plots-card', 'data-testid': 'plots-section' }, h('h2', {}, 'Plots'), plotsElement);
}

/** The stops with their ZUPT verdicts, the rides and the position transfer: only for an
 * evaluation whose heading changes came from a navigation. */
function navigationSections(report) {
  if (!report) return [];
  return [
    section('Stops: ZUPT test', 'zupt-section', stopsTable(report)),
    section('Rides', 'rides-section', ridesTable(report)),
    section('Position transfer head → foot', 'position-transfer-section', positionTransferTable(report)),
  ];
}

function render(evaluation, campaign, names, plotsElement) {
  const result = evaluation.result;
  const superseded = evaluation.superseded_by_id;
  return [
    h('section', { class: 'card' },
      h('div', { class: 'card-head' },
        h('h1', { 'data-testid': 'evaluation-title' },
          `${campaign?.name ?? result.campaign}: evaluation ${evaluation.sequence}`),
        superseded ? h('a', { class: 'badge state-queued', href: `#/evaluations/${superseded}` }, 'superseded: see the newer one')
          : h('span', { class: 'badge state-succeeded' }, 'current')),
      h('p', { class: 'lead' }, `${result.campaign} · on net ${evaluation.provenance.net_version_name} · computed ${when(evaluation.created_at)}`),
      // t_u and its deviation first: what a surveyor takes away, on a phone too.
      headlineBearings(result),
      keyFigures(evaluation),
      downloads(evaluation),
      result.warnings?.length ? h('div', { class: 'notice warn' }, h('strong', {}, 'Worth a look'),
        h('ul', {}, result.warnings.map((w) => h('li', {}, w)))) : null),
    section('Grid bearing at the foot', 'results', footBearingsTable(result)),
    evaluation.changes ? section('Change against the superseded evaluation', 'changes-section', changesTables(evaluation.changes)) : null,
    section('ΔΨ', 'delta-psi', deltaPsiTable(result)),
    plotsCard(plotsElement),
    section('Runs', 'runs', runsTable(result)),
    ...navigationSections(evaluation.navigation_report),
    section('Exclusions', 'exclusions', exclusionsTable(result), outlierTable(result)),
    section('Far targets', 'far-targets', farTargetsTable(result)),
    section('Accuracy', 'accuracy', budgetsTable(result), comparisonTable(result.gyro_comparison)),
    section('Provenance', 'provenance-section', provenance(evaluation, names)),
  ];
}


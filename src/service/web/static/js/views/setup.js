// The field workflow on the campaign page: the campaign's set-up (the roles of the
// instrument's point names), edited as JSON and saved as its next version; and how the
// newest evaluation split the GSI session files into sets and gave each set its stop.

import { api, apiAll, blob } from '../api.js';
import { h, replace, table } from '../dom.js';
import { num, shortId, when } from '../format.js';
import { showProblem } from './problem.js';

/** A set-up to start from when the campaign has none: every field the service reads. */
const TEMPLATE = {
  campaign: 'Campaign name',
  time_scale: 'the IMU recording’s time base, e.g. GPS seconds of week',
  gsi_clock_offset_s: 0,
  head: {
    station: 'head station (net point id)',
    far_targets: [{ point: 'far target (net point id)', names: ['instrument name, if another'] }],
    anchor_mirror: ['instrument name'], plate_mirror: ['instrument name'],
    gap1: ['instrument name'], gap1_unlevelled: ['instrument name'],
  },
  foot: {
    station: 'foot station (net point id)',
    far_targets: [{ point: 'far target (net point id)' }],
    anchor_mirror: ['instrument name'], plate_mirror: ['instrument name'], gap1: ['instrument name'],
  },
};

/** The card's content: `files` are the campaign's files (newest last); `onSaved` reloads. */
export function setupPanel(campaignId, files, onSaved) {
  const setups = files.filter((f) => f.detected_format === 'setup-json' && !f.retired_at);
  const newest = setups[setups.length - 1];
  const editor = h('textarea', {
    class: 'code', rows: 18, spellcheck: 'false', 'data-testid': 'setup-editor',
    'aria-label': 'The campaign’s set-up as JSON',
  });
  const result = h('div', { 'aria-live': 'polite', 'data-testid': 'setup-result' });
  const save = h('button', { type: 'button', 'data-testid': 'setup-save' },
    newest ? 'Save as a new version' : 'Save the set-up');
  save.onclick = async () => {
    showProblem(result, null);
    let doc;
    try {
      doc = JSON.parse(editor.value);
    } catch (error) {
      replace(result, h('div', { class: 'notice warn' }, `Not JSON: ${error.message}`));
      return;
    }
    save.disabled = true;
    try {
      const query = new URLSearchParams({ kind: 'protocol', filename: 'setup.json' });
      const stored = await api(`/api/v1/campaigns/${campaignId}/files?${query}`,
        { method: 'POST', json: doc });
      replace(result, h('div', { class: 'notice ok' },
        `Saved as file ${shortId(stored.id)}; the campaign is evaluated again with it once its recording is navigated.`));
      onSaved();
    } catch (error) {
      showProblem(result, error, 'The set-up was not saved');
    } finally {
      save.disabled = false;
    }
  };
  const intro = newest
    ? h('p', { class: 'hint' },
      `Version ${setups.length} of ${when(newest.uploaded_at)} by ${newest.uploaded_by}. `
      + 'Every save is a new version; earlier ones stay with the evaluations that used them. '
      + 'To correct how sets were placed, give set_stops (the stop of every set, in file order) '
      + 'or sets_per_stop for the station.')
    : h('p', { class: 'hint' },
      'No set-up yet. With a set-up, one GSI file per station for the whole session (upload it '
      + 'as a measurement protocol with only the station named) and the IMU recording are enough: '
      + 'the protocol is assembled on the recording’s stops.');
  (async () => {
    if (!newest) {
      editor.value = JSON.stringify(TEMPLATE, null, 2);
      return;
    }
    try {
      const { blob: body } = await blob(`/api/v1/files/${newest.id}/content`, '*/*');
      editor.value = JSON.stringify(JSON.parse(await body.text()), null, 2);
    } catch (error) {
      showProblem(result, error, 'The set-up cannot be loaded');
    }
  })();
  return h('div', { class: 'stack' }, intro, editor, h('div', { class: 'actions' }, save), result);
}

/** How the newest evaluation assembled its protocol, or why there is nothing to show. */
export async function assemblyPanel(campaignId) {
  const evaluations = await apiAll(`/api/v1/campaigns/${campaignId}/evaluations`);
  const newest = evaluations[evaluations.length - 1];
  if (!newest) return h('p', { class: 'hint' }, 'No evaluation yet.');
  let assembly;
  try {
    assembly = await api(`/api/v1/evaluations/${newest.id}/assembly`);
  } catch (error) {
    if (error.status === 404) {
      return h('p', { class: 'hint' }, `Evaluation No. ${newest.sequence} used a written JSON protocol.`);
    }
    throw error;
  }
  const stopOf = (a) => {
    const w = (a.station === 'head' ? assembly.stops.head : assembly.stops.foot)[a.stop - 1];
    return w ? `${a.stop} (${num(w.start_s, 0)}–${num(w.end_s, 0)} s)` : String(a.stop);
  };
  const by = { time: 'its time word', set_up: 'the set-up’s set_stops', order: 'its place in the file' };
  return h('div', { class: 'stack' },
    h('p', { class: 'hint' },
      `Evaluation No. ${newest.sequence}: ${assembly.protocol.runs.length} runs from the recording’s travels, `
      + `${assembly.protocol.set_measurements.length} set measurements from ${assembly.assignments.length} sets.`),
    table({
      caption: 'Every set of the GSI session files and the stop it was given',
      testid: 'assembly-table',
      columns: [
        { label: 'Station', rowHeader: true }, { label: 'File' }, { label: 'Set', numeric: true },
        { label: 'Lines' }, { label: 'Time [s]', numeric: true }, { label: 'Stop' },
        { label: 'Set measurement' }, { label: 'Placed by' },
      ],
      rows: assembly.assignments.map((a) => ({
        cells: [
          a.station, a.source, String(a.set), `${a.first_line}–${a.last_line}`,
          a.time_s == null ? '—' : num(a.time_s, 0), stopOf(a), a.set_measurement,
          h('span', { 'data-testid': 'assigned-by' }, by[a.assigned_by] ?? a.assigned_by),
        ],
      })),
    }));
}

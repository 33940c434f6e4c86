// One campaign: its files and the upload form, its jobs, and its evaluations.

import { api, apiAll, download } from '../api.js';
import { field, h, replace, table } from '../dom.js';
import { bytes, mgon, num, percent, short, shortId, when } from '../format.js';
import { mediaTypeFor, uploadFile } from '../upload.js';
import { netNamer } from './campaigns.js';
import { jobsPanel } from './jobs.js';
import { ridesTable, stopsTable } from './navigation.js';
import { showProblem } from './problem.js';
import { assemblyPanel, setupPanel } from './setup.js';

const KINDS = {
  protocol: 'Measurement protocol (JSON protocol or set-up, Leica GSI-8/16 set measurement or station session)',
  imu: 'IMU recording (IMR, iXCOM, PSINS, KF-GINS, CSV …)',
  attitude: 'Attitude table (CSV or text)',
};
const IMU_FORMATS = ['imr', 'ixcom', 'psins', 'kf-gins', 'csv'];

export function campaignView(container, campaignId) {
  const files = new Map();
  const fileName = (id) => {
    const f = files.get(id);
    return f ? (f.filename ?? `${f.kind} ${short(f.sha256, 8)}`) : `file ${shortId(id)}`;
  };

  const headSlot = h('div', { class: 'loading' }, 'Loading campaign …');
  const filesSlot = h('div', { 'data-testid': 'files' });
  const evaluationsSlot = h('div', { 'data-testid': 'evaluations' });
  const setupSlot = h('div', { 'data-testid': 'setup' });
  const assemblySlot = h('div', { 'data-testid': 'assembly' });
  let setupDrawn = '';
  const evaluateErrors = h('div', { 'aria-live': 'polite' });

  const loadFiles = async () => {
    try {
      const list = await apiAll(`/api/v1/campaigns/${campaignId}/files`);
      const unseen = list.some((f) => !files.has(f.id));
      for (const f of list) files.set(f.id, f);
      replace(filesSlot, filesTable(list));
      // Drawn again only when the set-ups change, so that an edit in progress survives
      // the jobs' refreshes.
      const setups = list.filter((f) => f.detected_format === 'setup-json' && !f.retired_at)
        .map((f) => f.id).join();
      if (setups !== setupDrawn || !setupSlot.hasChildNodes()) {
        setupDrawn = setups;
        replace(setupSlot, setupPanel(campaignId, list, () => { loadFiles(); jobs.refresh(); }));
      }
      // Jobs drawn before their file was known name it by id; draw them again.
      if (unseen) jobs.redraw();
    } catch (error) {
      showProblem(filesSlot, error, 'The files cannot be loaded');
    }
  };
  const loadEvaluations = async () => {
    try {
      const list = await apiAll(`/api/v1/campaigns/${campaignId}/evaluations`);
      replace(evaluationsSlot, evaluationsTable(list));
    } catch (error) {
      showProblem(evaluationsSlot, error, 'The evaluations cannot be loaded');
    }
    try {
      replace(assemblySlot, await assemblyPanel(campaignId));
    } catch (error) {
      showProblem(assemblySlot, error, 'The assembly cannot be loaded');
    }
  };

  // The newest navigation of the recordings, before any evaluation: a stop that fails the
  // ZUPT test is to be repeated while the crew is still at the shaft.
  const navigationsSlot = h('div', { 'data-testid': 'campaign-navigations' }, h('p', { class: 'hint' }, 'Loading…'));
  const loadNavigations = async () => {
    try {
      const list = await api(`/api/v1/campaigns/${campaignId}/navigations`);
      if (!list.length) {
        replace(navigationsSlot, h('p', { class: 'hint' }, 'No recording has been navigated yet.'));
        return;
      }
      const newest = list[0];
      const verdict = newest.failed_stops
        ? h('p', { class: 'notice warn', 'data-testid': 'navigation-verdict' },
          `${newest.failed_stops} of ${newest.stops.length} stops failed the ZUPT test: repeat them.`)
        : h('p', { class: 'notice ok', 'data-testid': 'navigation-verdict' },
          `All ${newest.stops.length} stops passed the ZUPT test.`);
      replace(navigationsSlot,
        h('p', { class: 'hint' },
          `Navigation ${shortId(newest.id)} of ${when(newest.created_at)}: ${newest.travels} travels`
          + (newest.failed_travels ? `, ${newest.failed_travels} could not be navigated` : '')
          + (list.length > 1 ? `; ${list.length - 1} older navigation(s) of these recordings` : '') + '.'),
        verdict, stopsTable(newest), ridesTable(newest));
    } catch (error) {
      showProblem(navigationsSlot, error, 'The navigations cannot be loaded');
    }
  };

  const jobs = jobsPanel(campaignId, {
    fileName,
    onFinished: () => { loadFiles(); loadEvaluations(); loadNavigations(); },
  });

  const evaluate = h('button', { type: 'button', 'data-testid': 'evaluate' }, 'Evaluate now');
  evaluate.addEventListener('click', async () => {
    evaluate.disabled = true;
    showProblem(evaluateErrors, null);
    try {
      const job = await api(`/api/v1/campaigns/${campaignId}/evaluations`, {
        method: 'POST',
        headers: { 'Idempotency-Key': `page-${crypto.randomUUID()}` },
      });
      jobs.watch(job);
      jobs.refresh();
    } catch (error) {
      showProblem(evaluateErrors, error, 'The evaluation was not started');
    } finally {
      evaluate.disabled = false;
    }
  });

  container.append(
    h('nav', { class: 'crumbs', 'aria-label': 'Breadcrumb' }, h('a', { href: '#/' }, 'Campaigns'), ' / ', h('span', { id: 'crumb' }, '…')),
    h('section', { class: 'card' }, headSlot),
    h('section', { class: 'card' },
      h('h2', {}, 'Upload a file'),
      uploadForm(campaignId, () => { loadFiles(); jobs.refresh(); })),
    h('section', { class: 'card' }, h('h2', {}, 'Set-up: the roles of the instrument’s point names'), setupSlot),
    h('section', { class: 'card' }, h('h2', {}, 'GSI sessions: sets and their stops'), assemblySlot),
    h('section', { class: 'card' }, h('h2', {}, 'Jobs'), jobs.element),
    h('section', { class: 'card' }, h('h2', {}, 'Navigation: stops and rides'), navigationsSlot),
    h('section', { class: 'card' },
      h('div', { class: 'card-head' }, h('h2', {}, 'Evaluations'), evaluate),
      h('p', { class: 'hint' }, 'An evaluation uses the newest JSON protocol (with its GSI set measurements) or set-up (with the GSI sessions), and the heading input, on the campaign’s current net version.'),
      evaluateErrors,
      evaluationsSlot),
    h('section', { class: 'card' }, h('h2', {}, 'Files'), filesSlot));

  (async () => {
    try {
      const [campaign, lineages, versions] = await Promise.all([
        api(`/api/v1/campaigns/${campaignId}`), apiAll('/api/v1/lineages'), apiAll('/api/v1/nets'),
      ]);
      document.getElementById('crumb').textContent = campaign.name;
      document.title = `${campaign.name} · bearing-transfer`;
      const p = campaign.head_position;
      headSlot.className = '';
      replace(headSlot,
        h('h1', { 'data-testid': 'campaign-title' }, campaign.name),
        h('dl', { class: 'facts' },
          h('dt', {}, 'Site'), h('dd', {}, campaign.site),
          h('dt', {}, 'Net'), h('dd', {}, netNamer(lineages, versions)(campaign.net)),
          h('dt', {}, 'Head position'), h('dd', {},
            `${num(p.latitude_deg, 6)}° N, ${num(p.longitude_deg, 6)}° E, ${num(p.height_m, 1)} m ellipsoidal`),
          h('dt', {}, 'Created'), h('dd', {}, `${when(campaign.created_at)} by ${campaign.created_by}`),
          campaign.archived_at ? h('dt', {}, 'Archived') : null,
          campaign.archived_at
            ? h('dd', { 'data-testid': 'archived' }, `${when(campaign.archived_at)} by ${campaign.archived_by}: it takes no new files, evaluations or settings`)
            : null),
        campaign.description ? h('p', {}, campaign.description) : null,
        campaign.archived_at ? restoreButton(campaign) : archiveButton(campaign));
    } catch (error) {
      headSlot.className = '';
      showProblem(headSlot, error, 'The campaign cannot be loaded');
    }
  })();
  loadFiles();
  loadEvaluations();
  loadNavigations();

  return () => jobs.stop();

  function filesTable(list) {
    return table({
      caption: 'Uploaded files, oldest first; a file’s name downloads it',
      empty: 'No files yet.',
      columns: [
        { label: 'File', rowHeader: true }, { label: 'Kind' }, { label: 'Format' },
        { label: 'Size', numeric: true }, { label: 'sha-256' }, { label: 'Content' },
        { label: 'Uploaded' }, { label: 'In use' },
      ],
      rows: list.map((f) => ({
        class: f.retired_at ? 'superseded' : null,
        cells: [
          h('button', {
            type: 'button', class: 'link', title: 'Download the file as uploaded',
            onclick: (e) => fileDownload(e.currentTarget, f),
          }, f.filename ?? '(no name)'),
          f.kind, f.detected_format ?? '—', bytes(f.size_bytes),
          h('code', { title: f.sha256 }, short(f.sha256)),
          analysisCell(f),
          h('span', {}, when(f.uploaded_at), h('div', { class: 'sub' }, f.uploaded_by)),
          retireCell(f, loadFiles),
        ],
      })),
    });
  }

  function evaluationsTable(list) {
    const newestFirst = [...list].reverse();
    return table({
      caption: 'Evaluations, newest first; results are never overwritten',
      empty: 'No evaluations yet. Upload a JSON protocol, then evaluate.',
      columns: [
        { label: 'Evaluation', rowHeader: true, nowrap: true }, { label: 'Status' },
        { label: 'Mean deviation, screened [mgon]', numeric: true }, { label: 'Net version' },
        { label: 'Computed' }, { label: 'Trigger' },
      ],
      rows: newestFirst.map((e) => ({
        class: e.superseded_by_id ? 'superseded' : null,
        cells: [
          h('a', { href: `#/evaluations/${e.id}`, 'data-testid': 'open-evaluation' }, `No. ${e.sequence}`),
          e.superseded_by_id ? 'superseded' : h('span', { class: 'badge state-succeeded' }, 'current'),
          mgon(e.screened_mean_deviation_mgon), e.provenance.net_version_name,
          when(e.created_at), triggerText(e.provenance.trigger),
        ],
      })),
    });
  }
}

export function triggerText(trigger) {
  if (!trigger) return '—';
  if (trigger.kind === 'user') return `by ${trigger.token_name}`;
  if (trigger.kind === 'net_revision') return 'net revision';
  return trigger.kind;
}

function analysisCell(f) {
  const a = f.analysis;
  switch (f.analysis_state) {
    case 'pending': return h('span', { class: 'badge state-queued' }, 'being decoded');
    case 'invalid':
      return h('div', {}, h('span', { class: 'badge state-failed' }, 'invalid'),
        h('div', { class: 'sub' }, a?.message ?? ''));
    case 'valid': {
      if (a && a.shaft_station) {
        const lines = a.sets.map((s) => `${s.first_line}–${s.last_line}`).join(', ');
        return h('div', { 'data-testid': 'session-analysis' }, h('span', { class: 'badge state-succeeded' }, 'valid'),
          h('div', { class: 'sub', title: `lines of the sets: ${lines}` },
            `session at the ${a.shaft_station} station ${a.station}: ${a.sets.length} sets, `
            + `${a.pointings} pointings${a.timed ? ', with time words' : ', no time words'}`));
      }
      if (a && a.head_station && !Number.isFinite(a.run_count)) {
        return h('div', {}, h('span', { class: 'badge state-succeeded' }, 'valid'),
          h('div', { class: 'sub' }, `set-up: head ${a.head_station}, foot ${a.foot_station}`));
      }
      if (a && Number.isFinite(a.sample_count)) {
        const rate = Number.isFinite(a.measured_rate_hz) ? `, ${num(a.measured_rate_hz, 1)} Hz` : '';
        return h('div', {}, h('span', { class: 'badge state-succeeded' }, 'valid'),
          h('div', { class: 'sub' }, `${a.sample_count} samples, ${num(a.duration_s, 1)} s${rate}`));
      }
      return h('span', { class: 'badge state-succeeded' }, 'valid');
    }
    default: return h('span', { class: 'sub' }, 'checked on upload');
  }
}

/** Archiving a campaign: it takes nothing new and is not re-evaluated; all it holds stays. */
function archiveButton(campaign) {
  const button = h('button', {
    type: 'button', class: 'secondary', 'data-testid': 'archive-campaign',
    title: 'No new files, evaluations or settings; a net revision no longer re-evaluates it; all it holds stays readable',
  }, 'Archive campaign');
  button.onclick = async () => {
    if (!window.confirm(`Archive ${campaign.name}? It takes no new files, evaluations or settings.`)) return;
    button.disabled = true;
    try {
      await api(`/api/v1/campaigns/${campaign.id}`, { method: 'DELETE' });
      window.location.reload();
    } catch (error) {
      button.disabled = false;
      showProblem(button.parentElement, error, 'Not archived');
    }
  };
  return button;
}

/** An archived campaign can be taken back into use; its next evaluation applies a net
 * revision published meanwhile. */
function restoreButton(campaign) {
  const button = h('button', {
    type: 'button', class: 'secondary', 'data-testid': 'restore-campaign',
    title: 'It takes files, evaluations and settings again; net revisions re-evaluate it',
  }, 'Restore campaign');
  button.onclick = async () => {
    button.disabled = true;
    try {
      await api(`/api/v1/campaigns/${campaign.id}/restore`, { method: 'POST' });
      window.location.reload();
    } catch (error) {
      button.disabled = false;
      showProblem(button.parentElement, error, 'Not restored');
    }
  };
  return button;
}

/** A file in use can be retired: no new evaluation reads it; its record, bytes and the
 * evaluations that used it stay, and uploading it again puts it back in use. */
function retireCell(f, onRetired) {
  if (f.retired_at) {
    return h('span', {}, 'retired', h('div', { class: 'sub' }, `${when(f.retired_at)} by ${f.retired_by}`));
  }
  const button = h('button', {
    type: 'button', class: 'secondary', 'data-testid': 'retire-file',
    title: 'No new evaluation reads it; its record, its bytes and the evaluations that used it stay',
  }, 'Retire');
  button.onclick = async () => {
    if (!window.confirm(`Retire ${f.filename ?? f.id}? Uploading it again puts it back in use.`)) return;
    button.disabled = true;
    try {
      await api(`/api/v1/files/${f.id}`, { method: 'DELETE' });
      onRetired();
    } catch (error) {
      button.disabled = false;
      showProblem(button.parentElement, error, 'Not retired');
    }
  };
  return button;
}

async function fileDownload(button, f) {
  button.disabled = true;
  try {
    await download(`/api/v1/files/${f.id}/content`, '*/*', f.filename ?? `${f.sha256}.bin`);
  } catch (error) {
    button.after(h('div', { class: 'job-error' }, `Not downloaded: ${error.message}`));
  } finally {
    button.disabled = false;
  }
}

function uploadForm(campaignId, onUploaded) {
  const kind = h('select', { name: 'kind', 'data-testid': 'upload-kind' },
    Object.entries(KINDS).map(([value, label]) => h('option', { value }, label)));
  const file = h('input', { type: 'file', name: 'file', required: true, 'data-testid': 'upload-file' });
  const imuFormat = h('select', { name: 'format' },
    h('option', { value: '' }, 'recognise from the content'),
    IMU_FORMATS.map((f) => h('option', { value: f }, f)));
  const imuOptions = h('div', { class: 'grid two' }, field('IMU format', imuFormat));
  const gsi = {
    set_id: h('input', { name: 'set_id', placeholder: 'S1' }),
    station: h('input', { name: 'station', placeholder: 'point id' }),
    time_s: h('input', { name: 'time_s', type: 'number', step: 'any' }),
    single_face_targets: h('input', { name: 'single_face_targets', placeholder: 'AM, GAP1' }),
  };
  const singleFace = h('input', { type: 'checkbox', name: 'single_face' });
  const gsiOptions = h('details', { class: 'gsi' },
    h('summary', {}, 'GSI file (only for .gsi files): one set measurement, or a station’s session'),
    h('p', { class: 'hint' }, 'For a station’s whole session give only the station: its sets are found with the campaign’s set-up.'),
    h('div', { class: 'grid two' },
      field('Set measurement id', gsi.set_id, 'as the JSON protocol’s runs reference it'),
      field('Station', gsi.station),
      field('Time [s]', gsi.time_s, 'on the campaign’s time scale'),
      field('Single-face targets', gsi.single_face_targets, 'comma-separated GSI names')),
    h('label', { class: 'check' }, singleFace, ' The whole measurement is single-face'));

  const bar = h('progress', { max: 1, value: 0, 'data-testid': 'upload-progress' });
  const barText = h('span', { class: 'num', 'data-testid': 'upload-progress-text' });
  const progress = h('div', { class: 'upload-progress', hidden: true }, bar, barText);
  const result = h('div', { 'aria-live': 'polite', 'data-testid': 'upload-result' });
  const submit = h('button', { type: 'submit', 'data-testid': 'upload-submit' }, 'Upload');
  const abort = h('button', { type: 'button', class: 'secondary', hidden: true }, 'Cancel upload');
  let current = null;

  const sync = () => {
    imuOptions.hidden = kind.value !== 'imu';
    gsiOptions.hidden = kind.value !== 'protocol';
  };
  kind.addEventListener('change', sync);
  sync();
  abort.addEventListener('click', () => current?.abort());

  return h('form', {
    class: 'stack',
    onsubmit: async (event) => {
      event.preventDefault();
      const chosen = file.files[0];
      if (!chosen) return;
      const query = new URLSearchParams({ kind: kind.value, filename: chosen.name });
      if (kind.value === 'imu' && imuFormat.value) query.set('format', imuFormat.value);
      const contentType = mediaTypeFor(kind.value, chosen);
      if (kind.value === 'protocol' && contentType !== 'application/json') {
        for (const [name, input] of Object.entries(gsi)) {
          if (input.value.trim()) query.set(name, input.value.trim());
        }
        if (singleFace.checked) query.set('single_face', 'true');
      }
      submit.disabled = true;
      abort.hidden = false;
      progress.hidden = false;
      showProblem(result, null);
      const show = (loaded, total) => {
        bar.value = total ? loaded / total : 0;
        barText.textContent = `${bytes(loaded)} of ${bytes(total)} (${percent(total ? loaded / total : 0)})`;
      };
      show(0, chosen.size);
      current = uploadFile(`/api/v1/campaigns/${campaignId}/files?${query}`, chosen, contentType, show);
      try {
        const { status, body } = await current.promise;
        replace(result, h('div', { class: 'notice ok' },
          h('strong', {}, status === 201 ? 'Stored. ' : 'Already stored: these bytes were uploaded before. '),
          `${body.filename ?? chosen.name}, ${bytes(body.size_bytes)}, ${body.detected_format ?? body.kind}, sha-256 `,
          h('code', { title: body.sha256 }, short(body.sha256, 16)),
          body.kind === 'imu' ? ' — the recording is decoded by a job below.' : null));
        file.value = '';
        onUploaded(body);
      } catch (error) {
        showProblem(result, error, 'The file was not stored');
      } finally {
        current = null;
        submit.disabled = false;
        abort.hidden = true;
      }
    },
  },
  h('div', { class: 'grid two' }, field('What it is', kind), field('File', file)),
  imuOptions,
  gsiOptions,
  h('div', { class: 'actions' }, submit, abort),
  progress,
  result);
}

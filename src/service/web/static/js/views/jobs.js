// Jobs, polled while any is queued or running: state, progress fraction and message,
// attempts, error, and a cancel button. The panel lists one campaign's jobs on its page,
// or every campaign's jobs (with the campaign named) in the jobs view.

import { api, apiAll } from '../api.js';
import { h, replace } from '../dom.js';
import { percent, shortId, when } from '../format.js';
import { showProblem } from './problem.js';

const ACTIVE = new Set(['queued', 'running']);
const FAST_POLL_MS = 700;
const SLOW_POLL_MS = 5000;

const KIND_LABELS = {
  evaluate: 'Evaluation',
  decode: 'Decode IMU recording',
  navigate: 'Navigation',
};

export const kindLabel = (kind) => KIND_LABELS[kind] ?? kind;

/**
 * A panel listing the jobs of `campaignId`, or of every campaign when it is null.
 * `fileName(id)` names a job's file; `campaignName(id)`, when given, names its campaign
 * (with a link); `query()` adds filters to the request; `onFinished(job)` is called once
 * for every job seen going from queued/running to done. Returns { element, refresh, stop }.
 */
export function jobsPanel(campaignId, { fileName, campaignName, query, onFinished, onLoaded }) {
  const slot = h('div', { 'data-testid': 'jobs' }, h('p', { class: 'loading' }, 'Loading jobs …'));
  const errors = h('div', { 'aria-live': 'polite' });
  const element = h('div', {}, errors, slot);
  const lastState = new Map();
  let timer = null;
  let stopped = false;
  let inFlight = null;
  let loaded = false;

  const schedule = (jobs) => {
    if (stopped) return;
    clearTimeout(timer);
    const busy = jobs.some((j) => ACTIVE.has(j.state));
    timer = setTimeout(refresh, busy ? FAST_POLL_MS : SLOW_POLL_MS);
  };

  const cancel = async (job, button) => {
    button.disabled = true;
    try {
      await api(`/api/v1/jobs/${job.id}/cancel`, { method: 'POST' });
      showProblem(errors, null);
    } catch (error) {
      showProblem(errors, error, 'The job was not cancelled');
    }
    refresh();
  };

  // A list rather than a table: a job's progress and error need the width, on a phone too.
  const item = (job) => {
    const active = ACTIVE.has(job.state);
    const fraction = job.progress?.fraction ?? 0;
    const progress = job.state === 'succeeded' ? 1 : fraction;
    const what = job.file_id ? fileName(job.file_id, job.campaign_id) : null;
    const campaign = campaignName && job.campaign_id
      ? h('a', { href: `#/campaigns/${job.campaign_id}`, 'data-testid': 'job-campaign' }, campaignName(job.campaign_id))
      : null;
    let action = null;
    if (active && !job.cancel_requested) {
      const button = h('button', { type: 'button', class: 'secondary small', 'data-testid': 'job-cancel' }, 'Cancel');
      button.addEventListener('click', () => cancel(job, button));
      action = button;
    } else if (job.evaluation_id) {
      action = h('a', { href: `#/evaluations/${job.evaluation_id}`, 'data-testid': 'job-evaluation' }, 'Open evaluation');
    }
    return h('li', { class: `job${active ? ' active' : ''}`, 'data-testid': 'job', dataset: { jobId: job.id, kind: job.kind, state: job.state } },
      h('div', { class: 'job-head' },
        h('strong', {}, kindLabel(job.kind)),
        campaign,
        what ? h('span', { class: 'sub' }, what) : null,
        h('span', { class: `badge state-${job.state}`, 'data-testid': 'job-state' }, job.state),
        job.cancel_requested && active ? h('span', { class: 'badge state-cancelled' }, 'cancel requested') : null,
        h('span', { class: 'job-action' }, action)),
      h('div', { class: 'job-progress' },
        h('progress', { max: 1, value: progress, 'aria-label': `progress of ${kindLabel(job.kind)}` }),
        h('span', { class: 'num' }, percent(progress))),
      h('div', { class: 'job-meta' },
        job.progress?.message ? h('span', { class: 'job-message', 'data-testid': 'job-message' }, job.progress.message) : null,
        h('span', { class: 'sub' }, `attempt ${job.attempts} of ${job.max_attempts} · created ${when(job.created_at)} by ${job.created_by}`,
          job.finished_at ? ` · finished ${when(job.finished_at)}` : null, ' · job ', h('code', { title: job.id }, shortId(job.id)))),
      job.error ? h('div', { class: 'job-error', 'data-testid': 'job-error' },
        job.error.message,
        job.error.retryable && job.state !== 'failed' ? ' (will be retried)' : null) : null);
  };

  let drawn = null;
  const draw = (jobs) => {
    drawn = jobs;
    replace(slot, jobs.length
      ? h('ul', { class: 'jobs', 'aria-label': 'Jobs, newest first' }, jobs.map(item))
      : h('p', { class: 'empty' }, 'No jobs yet. Uploading an IMU recording or evaluating starts one.'));
  };

  async function refresh() {
    if (stopped) return;
    if (inFlight) return inFlight;
    inFlight = (async () => {
      try {
        const params = new URLSearchParams({ limit: campaignId ? '50' : '200', ...(query?.() ?? {}) });
        if (campaignId) params.set('campaign_id', campaignId);
        const jobs = await api(`/api/v1/jobs?${params}`);
        if (stopped) return;
        await onLoaded?.(jobs);
        if (stopped) return;
        draw(jobs);
        for (const job of jobs) {
          // A job finished since the last poll: one seen active, or one that appeared
          // and finished in between (jobs listed at the first load are history).
          const before = lastState.get(job.id);
          const wasActive = before === undefined ? loaded : ACTIVE.has(before);
          if (wasActive && !ACTIVE.has(job.state)) onFinished?.(job);
          lastState.set(job.id, job.state);
        }
        loaded = true;
        showProblem(errors, null);
        schedule(jobs);
      } catch (error) {
        if (stopped) return;
        showProblem(errors, error, 'The jobs cannot be loaded');
        schedule([]);
      } finally {
        inFlight = null;
      }
    })();
    return inFlight;
  }

  /** Polls quickly for a while after something was started. */
  const refreshSoon = () => {
    clearTimeout(timer);
    timer = setTimeout(refresh, 100);
  };

  refresh();
  return {
    element,
    refresh: refreshSoon,
    /** Draws the jobs last fetched again (e.g. once their files' names are known). */
    redraw: () => { if (drawn) draw(drawn); },
    /** Marks a job as known to be active, so its completion is reported. */
    watch: (job) => lastState.set(job.id, job.state),
    stop: () => { stopped = true; clearTimeout(timer); },
  };
}

const STATES = ['queued', 'running', 'succeeded', 'failed', 'cancelled'];

/** Every campaign's jobs in one place (e.g. the re-evaluations a net revision started). */
export function jobsView(container) {
  const campaigns = new Map();
  const filesByCampaign = new Map();
  const state = h('select', { name: 'state', 'data-testid': 'jobs-state' },
    h('option', { value: '' }, 'any state'), STATES.map((s) => h('option', { value: s }, s)));
  const loadNames = async (jobs) => {
    if (!campaigns.size || jobs.some((j) => j.campaign_id && !campaigns.has(j.campaign_id))) {
      for (const c of await apiAll('/api/v1/campaigns').catch(() => [])) campaigns.set(c.id, c);
    }
    const wanted = new Set(jobs.filter((j) => j.file_id && j.campaign_id).map((j) => j.campaign_id));
    await Promise.all([...wanted].filter((id) => !filesByCampaign.has(id)).map(async (id) => {
      const files = await apiAll(`/api/v1/campaigns/${id}/files`).catch(() => []);
      filesByCampaign.set(id, new Map(files.map((f) => [f.id, f])));
    }));
  };
  const panel = jobsPanel(null, {
    campaignName: (id) => campaigns.get(id)?.name ?? `campaign ${shortId(id)}`,
    fileName: (id, campaignId) => filesByCampaign.get(campaignId)?.get(id)?.filename ?? `file ${shortId(id)}`,
    query: () => (state.value ? { state: state.value } : {}),
    onLoaded: loadNames,
  });
  state.addEventListener('change', () => panel.refresh());
  container.append(
    h('nav', { class: 'crumbs', 'aria-label': 'Breadcrumb' }, h('a', { href: '#/' }, 'Campaigns'), ' / ', 'Jobs'),
    h('section', { class: 'card', 'data-testid': 'all-jobs' },
      h('div', { class: 'card-head' }, h('h1', {}, 'Jobs of all campaigns'),
        h('label', { class: 'check' }, 'Show ', state)),
      h('p', { class: 'hint' }, 'Newest first: decoding, navigation and evaluation, whoever started them — a net revision re-evaluates every campaign that follows its lineage, and those evaluations are listed here together.'),
      panel.element));
  return () => panel.stop();
}

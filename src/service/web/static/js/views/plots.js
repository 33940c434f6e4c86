// The figures the server renders (SVG) for an evaluation, one per row at the full width
// of the page. The server lists them (GET /api/v1/evaluations/{id}/plots) with their own
// title, what each shows, and, for those that do not apply to this evaluation, why: the
// figures that exist come first, the others are folded into one line beneath them.
//
// An <img> cannot send the bearer token, so each plot is fetched with it and shown from a
// blob: URL (an SVG in an <img> runs no script). A click on a plot opens it at full size.

import { api, blob, download } from '../api.js';
import { h, replace } from '../dom.js';
import { problemBox } from './problem.js';

const SVG = 'image/svg+xml';

/** A figure that loads one plot. Returns { element, revoke }. */
function plotFigure(entry) {
  const frame = h('div', { class: 'plot-frame loading' }, 'Rendering …');
  const save = h('button', { type: 'button', class: 'link' }, 'Download SVG');
  save.addEventListener('click', () => download(entry.href, SVG, `${entry.figure}.svg`)
    .catch((e) => frame.append(problemBox(e))));
  const enlarge = h('a', { class: 'plot-enlarge', target: '_blank', rel: 'noopener', hidden: true }, 'Open full size');
  let objectUrl = null;
  blob(entry.href, SVG).then(({ blob: data }) => {
    objectUrl = URL.createObjectURL(data);
    frame.className = 'plot-frame';
    enlarge.href = objectUrl;
    enlarge.hidden = false;
    replace(frame, h('a', { href: objectUrl, target: '_blank', rel: 'noopener', title: 'Open full size' },
      h('img', { src: objectUrl, alt: `${entry.title}. ${entry.shows}`, 'data-testid': 'plot-image', dataset: { figure: entry.figure } })));
  }).catch((error) => {
    frame.className = 'plot-frame';
    // Listed as applying, yet the server could not draw it (e.g. no travel matched a run):
    // said calmly with the server's reason. Anything else is a failure and shown as one.
    const notDrawn = [404, 409].includes(error?.status);
    replace(frame, notDrawn
      ? h('p', { class: 'empty', 'data-testid': 'plot-not-drawn' }, `Not drawn: ${error.message}`)
      : problemBox(error, 'This plot cannot be shown'));
    save.hidden = true;
  });
  return {
    element: h('figure', { class: 'plot', 'data-testid': 'plot', dataset: { figure: entry.figure } },
      frame,
      h('figcaption', {},
        h('strong', {}, entry.title), ' ', h('span', { class: 'plot-shows' }, entry.shows), ' ',
        h('span', { class: 'plot-actions' }, enlarge, ' ', save))),
    revoke: () => objectUrl && URL.revokeObjectURL(objectUrl),
  };
}

/** "A, B and C" */
function listing(names) {
  return names.length < 2 ? names.join('') : `${names.slice(0, -1).join(', ')} and ${names.at(-1)}`;
}

/** The figures that do not apply, one line per reason. */
function notApplicable(entries) {
  const byReason = new Map();
  for (const e of entries) byReason.set(e.not_applicable, [...(byReason.get(e.not_applicable) ?? []), e.title]);
  return [...byReason].map(([reason, titles]) => h('p', { class: 'empty', 'data-testid': 'plots-not-applicable' },
    `Not drawn for this evaluation: ${listing(titles)} (${reason}).`));
}

/** The plots section of an evaluation. Returns { element, revoke }. */
export function plotsSection(evaluationId) {
  const slot = h('div', { class: 'plots', 'data-testid': 'plots' }, h('p', { class: 'loading' }, 'Looking for plots …'));
  const figures = [];
  api(`/api/v1/evaluations/${encodeURIComponent(evaluationId)}/plots`).then((entries) => {
    const drawn = entries.filter((e) => e.href);
    const folded = entries.filter((e) => !e.href);
    if (!entries.length) {
      replace(slot, h('p', { class: 'empty', 'data-testid': 'no-plots' }, 'This evaluation has no figures; its numbers are in the tables.'));
      return;
    }
    replace(slot,
      drawn.map((entry) => {
        const figure = plotFigure(entry);
        figures.push(figure);
        return figure.element;
      }),
      notApplicable(folded));
  }).catch((error) => replace(slot, problemBox(error, 'The plots cannot be listed')));
  return { element: slot, revoke: () => figures.forEach((f) => f.revoke()) };
}

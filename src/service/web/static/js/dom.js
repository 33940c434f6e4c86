// Building DOM nodes without innerHTML: every string from the API ends up as text, never
// as markup.

/**
 * Creates an element. `attrs`: `class`, `text`, `on<event>` handlers, `dataset`, boolean
 * attributes given as true/false, anything else as an attribute. Children: nodes,
 * strings (text), arrays (flattened), and null/undefined/false (skipped).
 */
export function h(tag, attrs = {}, ...children) {
  const el = document.createElement(tag);
  for (const [key, value] of Object.entries(attrs ?? {})) {
    if (value === undefined || value === null || value === false) continue;
    if (key === 'class') el.className = value;
    else if (key === 'text') el.textContent = value;
    else if (key === 'dataset') Object.assign(el.dataset, value);
    else if (key.startsWith('on') && typeof value === 'function') {
      el.addEventListener(key.slice(2), value);
    } else if (value === true) el.setAttribute(key, '');
    else el.setAttribute(key, String(value));
  }
  append(el, children);
  return el;
}

function append(el, children) {
  for (const child of children) {
    if (child === undefined || child === null || child === false) continue;
    if (Array.isArray(child)) append(el, child);
    else if (child instanceof Node) el.appendChild(child);
    else el.appendChild(document.createTextNode(String(child)));
  }
}

/** Replaces the children of `el`. */
export function replace(el, ...children) {
  el.replaceChildren();
  append(el, children);
  return el;
}

/**
 * A table inside a horizontally scrollable frame, so wide tables never widen the page.
 * Columns: { label, numeric, rowHeader, wide (free text, kept readable), nowrap, title,
 * key (a `data-column` on the header, for finding the column) }.
 * Rows: { cells, class }.
 */
export function table({ caption, columns, rows, empty = 'Nothing yet.', testid }) {
  if (!rows.length) return h('p', { class: 'empty', 'data-testid': testid }, empty);
  const cellClass = (c) => [c.numeric && 'num', c.wide && 'wide', c.nowrap && 'nowrap'].filter(Boolean).join(' ') || null;
  const cell = (c, i, value) => {
    const header = i === 0 && c.rowHeader;
    const content = c.wide ? h('div', { class: 'wide-text' }, value) : value;
    return h(header ? 'th' : 'td', { class: cellClass(c), scope: header ? 'row' : null }, content);
  };
  const body = rows.map((row) => h('tr', { class: row.class ?? null },
    columns.map((c, i) => cell(c, i, row.cells[i]))));
  return h('div', { class: 'table-wrap', 'data-testid': testid, tabindex: 0, role: 'region', 'aria-label': caption ?? 'table' },
    h('table', {},
      caption ? h('caption', { text: caption }) : null,
      h('thead', {}, h('tr', {}, columns.map((c) =>
        h('th', { scope: 'col', class: cellClass(c), title: c.title ?? null, 'data-column': c.key ?? null },
          h('span', { class: 'th-label' }, c.label))))),
      h('tbody', {}, body)));
}

/** A labelled form field. */
export function field(label, input, hint) {
  const id = input.id || `f-${Math.random().toString(36).slice(2, 10)}`;
  input.id = id;
  return h('div', { class: 'field' },
    h('label', { for: id }, label),
    input,
    hint ? h('small', { class: 'hint' }, hint) : null);
}

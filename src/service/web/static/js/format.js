// Numbers for surveyors: fixed decimals per unit, a real minus sign, and a dash for
// what is not known. Units are in the column headers, not repeated in the cells.

const MINUS = '\u2212';

/** `value` with `digits` decimals, or an em dash when it is missing or not finite. */
export function num(value, digits) {
  if (value === null || value === undefined || !Number.isFinite(value)) return '—';
  const text = Math.abs(value).toFixed(digits);
  const negative = value < 0 && Number(text) !== 0;
  return negative ? MINUS + text : text;
}

/** Directions and angles in gon: 0.1 mgon resolution, as the seed's tables. */
export const gon = (v) => num(v, 4);
/** Small angles in mgon. */
export const mgon = (v) => num(v, 2);
export const seconds = (v) => num(v, 1);
export const metres = (v) => num(v, 3);

export function bytes(n) {
  if (!Number.isFinite(n)) return '—';
  const units = ['B', 'KiB', 'MiB', 'GiB', 'TiB'];
  let value = n;
  let i = 0;
  while (value >= 1024 && i < units.length - 1) {
    value /= 1024;
    i += 1;
  }
  return i === 0 ? `${n} B` : `${value.toFixed(value < 10 ? 2 : 1)} ${units[i]}`;
}

/** The user's offset from UTC at `d`, as `UTC`, `UTC+01:00` or `UTC−03:30`. */
function zone(d) {
  const minutes = -d.getTimezoneOffset();
  if (minutes === 0) return 'UTC';
  const p = (n) => String(n).padStart(2, '0');
  const a = Math.abs(minutes);
  return `UTC${minutes < 0 ? MINUS : '+'}${p(Math.floor(a / 60))}:${p(a % 60)}`;
}

/** A timestamp as `YYYY-MM-DD hh:mm:ss UTC+01:00` in the user's time zone (ISO order,
 * 24 h, the zone named so a time read out to a colleague elsewhere is unambiguous). */
export function when(rfc3339) {
  if (!rfc3339) return '—';
  const d = new Date(rfc3339);
  if (Number.isNaN(d.getTime())) return rfc3339;
  const p = (n) => String(n).padStart(2, '0');
  return `${d.getFullYear()}-${p(d.getMonth() + 1)}-${p(d.getDate())} `
    + `${p(d.getHours())}:${p(d.getMinutes())}:${p(d.getSeconds())} ${zone(d)}`;
}

/** The first characters of a hash, with the whole in a tooltip by the caller. */
export const short = (text, n = 12) => (text ? text.slice(0, n) : '—');

/**
 * The distinguishing part of an id. UUIDv7 ids begin with their creation time, so ids
 * made within a minute share their first 8 hex digits; their last 8 (random) differ.
 */
export function shortId(id) {
  if (!id) return '—';
  const hex = String(id).replaceAll('-', '');
  return hex.length === 32 ? `…${hex.slice(-8)}` : String(id);
}

/** A heading change given in degrees (as the navigation reports it), in gon. */
export const gonOfDeg = (degrees) => (Number.isFinite(degrees) ? degrees * (400 / 360) : degrees);

export const percent = (fraction) => `${Math.round(Math.max(0, Math.min(1, fraction)) * 100)} %`;

/** `plate_mirror` → `plate mirror`, `gap1` → `GAP1`. */
export function reflector(name) {
  return { plate_mirror: 'plate mirror', gap1: 'GAP1', combined: 'combined' }[name] ?? name ?? '—';
}

export function selection(name) {
  return { all_runs: 'all runs', screened: 'screened' }[name] ?? name;
}

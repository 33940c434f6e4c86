// Drives the service's page in Debian's headless Chromium, as a surveyor would: sign in,
// create a campaign, upload files through the page, watch the jobs, open the evaluation
// with its tables and plots, download JSON and CSV, and the same pages at phone size.
//
// Started by tests/browser.rs, which runs the real server on 127.0.0.1 and passes:
//   BASE_URL         the server, e.g. http://127.0.0.1:41234
//   TOKEN            a surveyor token
//   PROTOCOL_FILE    a JSON measurement protocol to upload
//   BROKEN_PROTOCOL_FILE  a protocol with a syntax error, whose problem the page must show
//   IMU_FILE         an IMU recording to upload (decoded by a job)
//   NAVIGATED_CAMPAIGN    the campaign of NAVIGATED_EVALUATION
//   NAVIGATED_EVALUATION  an evaluation with a navigation's headings, whose first foot
//                    stop failed the ZUPT test
//   FIELD_CAMPAIGN   a campaign evaluated from field files alone (set-up, timed GSI
//                    sessions, recording)
//   NET_NAME         the name of the net lineage the campaign follows
//   NET_REVISION_FILE  the JSON body of a revision of that net, which NET_ADMIN_TOKEN
//                    publishes midway (as a net admin elsewhere would)
//   EXPECT_PLOTS     "1" when the API offers plot endpoints, so the page must show one
//   SCREENSHOT_DIR   where the screenshots go
//   CHROMIUM         the browser (default /usr/bin/chromium)
// Prints one line per step; exits non-zero on the first failure.

import assert from 'node:assert/strict';
import { mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { basename, join } from 'node:path';
import { chromium } from 'playwright-core';

const env = (name) => {
  const value = process.env[name];
  if (!value) throw new Error(`${name} is not set (tests/browser.rs sets it)`);
  return value;
};
const BASE = env('BASE_URL');
const TOKEN = env('TOKEN');
const SHOTS = env('SCREENSHOT_DIR');
const EXPECT_PLOTS = process.env.EXPECT_PLOTS === '1';
const WAIT = { timeout: 30_000 };
const DESKTOP = { width: 1366, height: 900 };
const PHONE = { width: 390, height: 844 };
/** The narrowest a plot may be shown on a desktop: its labels are drawn for 900 px. */
const MIN_PLOT_PX = 800;

const started = Date.now();
const step = (what) => console.log(`[${((Date.now() - started) / 1000).toFixed(1)} s] ${what}`);

const userData = mkdtempSync(join(tmpdir(), 'bearing-transfer-chromium-'));
const context = await chromium.launchPersistentContext(userData, {
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  headless: true,
  // The machine has no internet: without these, Chromium's own background connections
  // fail noisily. --headless is passed as well so the flags are exactly the documented set.
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking',
    '--disable-component-update', '--disable-sync', '--no-first-run'],
  viewport: DESKTOP,
  acceptDownloads: true,
});

const problems = [];
const foreignRequests = [];
function watch(page) {
  page.on('pageerror', (e) => problems.push(`uncaught exception: ${e.message}`));
  page.on('console', (m) => {
    // A failed fetch (the 401/409/422 this test provokes) is logged by Chromium itself.
    if (m.type() === 'error' && !m.text().startsWith('Failed to load resource')) {
      problems.push(`console error: ${m.text()}`);
    }
  });
  page.on('request', (r) => {
    const url = r.url();
    if (!url.startsWith(BASE) && !url.startsWith('blob:') && !url.startsWith('data:')) foreignRequests.push(url);
  });
}

/** The page fits its viewport: nothing scrolls sideways but the tables' own frames. */
async function assertNoSidewaysScroll(page, what) {
  const { scrollWidth, innerWidth } = await page.evaluate(() => ({
    scrollWidth: document.documentElement.scrollWidth, innerWidth: window.innerWidth,
  }));
  assert.ok(scrollWidth <= innerWidth, `${what}: the page is ${scrollWidth} px wide in a ${innerWidth} px viewport`);
}

/** Every plot on the page is loaded and at least `MIN_PLOT_PX` wide, or as wide as the
 * screen where the screen is narrower. */
async function assertPlotsReadable(page, what) {
  await page.waitForFunction(() => {
    const images = [...document.querySelectorAll('[data-testid=plot-image]')];
    return images.length > 0 && images.every((img) => img.complete && img.naturalWidth > 0);
  }, null, WAIT);
  const { widths, screen } = await page.evaluate(() => ({
    widths: [...document.querySelectorAll('[data-testid=plot-image]')]
      .map((img) => [img.dataset.figure, img.getBoundingClientRect().width]),
    screen: document.documentElement.clientWidth,
  }));
  const needed = Math.min(MIN_PLOT_PX, screen);
  for (const [figure, width] of widths) {
    assert.ok(width >= needed - 0.5, `${what}: the plot ${figure} is ${width} px wide, less than ${needed} px`);
  }
  return widths.length;
}

/** Whether the header cell of the column `key` of `table` is in view: inside the table's
 * frame without scrolling it, and inside the window. */
async function columnInView(page, table, key) {
  return page.locator(`[data-testid=${table}]`).evaluate((wrap, k) => {
    const th = wrap.querySelector(`th[data-column="${k}"]`);
    if (!th) return `no column ${k}`;
    const frame = wrap.getBoundingClientRect();
    const cell = th.getBoundingClientRect();
    const right = Math.min(frame.right, window.innerWidth);
    return wrap.scrollLeft === 0 && cell.left >= frame.left && cell.right <= right + 0.5
      ? true : `column ${k} spans ${cell.left}–${cell.right} px, the table shows ${frame.left}–${right} px`;
  }, key);
}

async function waitForJob(page, kind) {
  const job = page.locator(`[data-testid=job][data-kind=${kind}]`).first();
  await job.waitFor(WAIT);
  await page.waitForFunction((k) => {
    const el = document.querySelector(`[data-testid=job][data-kind=${k}]`);
    return el && ['succeeded', 'failed', 'cancelled'].includes(el.dataset.state);
  }, kind, WAIT);
  const state = await job.getAttribute('data-state');
  const error = await job.locator('[data-testid=job-error]').allTextContents();
  assert.equal(state, 'succeeded', `the ${kind} job ended ${state}: ${error.join(' ')}`);
  assert.equal(await job.locator('progress').evaluate((p) => p.value), 1);
  return job;
}

async function readDownload(page, click) {
  const [download] = await Promise.all([page.waitForEvent('download', WAIT), click()]);
  const path = await download.path();
  return { name: download.suggestedFilename(), text: readFileSync(path, 'utf8') };
}

try {
  const page = context.pages()[0] ?? await context.newPage();
  watch(page);

  step('the page loads and asks for a token');
  const response = await page.goto(`${BASE}/`);
  assert.equal(response.status(), 200);
  await page.getByRole('heading', { name: 'Sign in' }).waitFor(WAIT);
  await page.screenshot({ path: join(SHOTS, 'desktop-sign-in.png') });

  step('a wrong token is refused with the server\'s reason');
  await page.fill('[data-testid=token-input]', 'bt_not-a-real-token');
  await page.click('[data-testid=sign-in]');
  const refused = page.locator('[data-testid=problem]');
  await refused.waitFor(WAIT);
  assert.match(await refused.textContent(), /token is not known/);

  step('signing in with the surveyor token, kept on this device');
  await page.fill('[data-testid=token-input]', TOKEN);
  await page.check('input[name=remember]');
  await page.click('[data-testid=sign-in]');
  await page.getByRole('heading', { name: 'Campaigns' }).waitFor(WAIT);
  assert.equal(await page.evaluate(() => localStorage.getItem('bearing-transfer.token')), TOKEN);

  step('creating a campaign');
  const name = `Browser test ${new Date().toISOString()}`;
  await page.fill('[data-testid=campaign-name]', name);
  await page.fill('[data-testid=campaign-site]', 'Sedrun shaft, Gotthard base tunnel');
  // The head position is not prefilled (a placeholder only): a surveyor types it.
  for (const field of ['lat', 'lon', 'height']) {
    assert.equal(await page.inputValue(`[data-testid=campaign-${field}]`), '', `campaign-${field} is prefilled`);
  }
  assert.match(await page.getAttribute('[data-testid=campaign-lat]', 'placeholder'), /46\.68/);
  await page.fill('[data-testid=campaign-lat]', '46.68');
  await page.fill('[data-testid=campaign-lon]', '8.77');
  await page.fill('[data-testid=campaign-height]', '1390');
  const netOption = page.locator('[data-testid=campaign-net] option', { hasText: env('NET_NAME') }).first();
  await page.selectOption('[data-testid=campaign-net]', await netOption.getAttribute('value'));
  await page.click('[data-testid=campaign-create]');
  await page.locator('[data-testid=campaign-title]', { hasText: name }).waitFor(WAIT);
  const campaignUrl = page.url();

  step('a second campaign of the same name is refused, and the page says why');
  await page.goto(`${BASE}/#/`);
  await page.locator('[data-testid=campaign-list]').getByText(name).waitFor(WAIT);
  await page.fill('[data-testid=campaign-name]', name);
  await page.fill('[data-testid=campaign-site]', 'elsewhere');
  await page.fill('[data-testid=campaign-lat]', '47');
  await page.fill('[data-testid=campaign-lon]', '9');
  await page.fill('[data-testid=campaign-height]', '500');
  await page.click('[data-testid=campaign-create]');
  const conflict = page.locator('[data-testid=problem]');
  await conflict.waitFor(WAIT);
  assert.match(await conflict.locator('.problem-status').textContent(), /^409 /);
  assert.match(await conflict.locator('.problem-detail').textContent(), /\S/);
  await page.goto(campaignUrl);
  await page.locator('[data-testid=campaign-title]', { hasText: name }).waitFor(WAIT);

  step('a protocol with a syntax error is refused with its line and column');
  await page.selectOption('[data-testid=upload-kind]', 'protocol');
  await page.setInputFiles('[data-testid=upload-file]', env('BROKEN_PROTOCOL_FILE'));
  await page.click('[data-testid=upload-submit]');
  const unreadable = page.locator('[data-testid=upload-result] [data-testid=problem]');
  await unreadable.waitFor(WAIT);
  assert.match(await unreadable.textContent(), /line \d+, column \d+/);

  step('uploading the protocol, with the progress bar filling');
  await page.setInputFiles('[data-testid=upload-file]', env('PROTOCOL_FILE'));
  await page.click('[data-testid=upload-submit]');
  await page.locator('[data-testid=upload-result] .notice.ok').waitFor(WAIT);
  assert.match(await page.locator('[data-testid=upload-result]').textContent(), /Stored\./);
  assert.equal(await page.locator('[data-testid=upload-progress]').evaluate((p) => p.value), 1);
  assert.match(await page.locator('[data-testid=upload-progress-text]').textContent(), /100 %/);
  await page.locator('[data-testid=files]').getByText('protocol-json').waitFor(WAIT);

  step('uploading an IMU recording and watching its decode job');
  await page.selectOption('[data-testid=upload-kind]', 'imu');
  await page.setInputFiles('[data-testid=upload-file]', env('IMU_FILE'));
  await page.click('[data-testid=upload-submit]');
  await page.locator('[data-testid=upload-result] .notice.ok').waitFor(WAIT);
  const decodeJob = await waitForJob(page, 'decode');
  await decodeJob.getByText(basename(env('IMU_FILE'))).waitFor(WAIT);
  await page.locator('[data-testid=files] tr', { hasText: basename(env('IMU_FILE')) })
    .locator('.badge', { hasText: 'valid' }).waitFor(WAIT);

  step('evaluating, and waiting for the job');
  await page.click('[data-testid=evaluate]');
  const evaluateJob = await waitForJob(page, 'evaluate');
  await page.locator('[data-testid=evaluations] [data-testid=open-evaluation]').first().waitFor(WAIT);
  await page.screenshot({ path: join(SHOTS, 'desktop-campaign.png'), fullPage: true });
  await assertNoSidewaysScroll(page, 'campaign page, desktop');

  step('the evaluation: key figures, tables with units, provenance');
  await evaluateJob.locator('[data-testid=job-evaluation]').click();
  await page.locator('[data-testid=evaluation-title]').waitFor(WAIT);
  const deviation = await page.locator('[data-testid=key-deviation] .figure-value').textContent();
  assert.match(deviation, /^−?\d+\.\d\d mgon$/, `key figure: ${deviation}`);
  const headline = page.locator('[data-testid=headline-t-u]');
  assert.ok(await headline.count() >= 1, 'no t_u is shown');
  assert.match(await headline.first().textContent(), /^\d{1,3}\.\d{4} gon$/);
  const headers = await page.locator('[data-testid=foot-bearings-table] thead th').allTextContents();
  for (const header of ['t_u [gon]', 'Net bearing [gon]', 'Deviation [mgon]', 'σ t_u [mgon]']) {
    assert.ok(headers.includes(header), `no column ${header} in ${headers}`);
  }
  // Every column of numbers names its unit, but counts and test statistics.
  const DIMENSIONLESS = ['Runs', 'Sets', 'Round', 'Worst run', '|t|', 'Critical value',
    'Degrees of freedom', 'Value'];
  const numericHeaders = await page.locator('main thead th.num').allTextContents();
  assert.ok(numericHeaders.length > 30, `only ${numericHeaders.length} numeric columns`);
  const unitless = numericHeaders.filter((t) => !/\[(gon|mgon|m|s)\]$/.test(t) && !DIMENSIONLESS.includes(t));
  assert.deepEqual(unitless, [], 'columns of numbers without a unit, or angles not in gon');
  const runHeaders = await page.locator('[data-testid=runs-table] thead th').allTextContents();
  for (const header of ['Descent Δheading [gon]', 'Ascent Δheading [gon]']) {
    assert.ok(runHeaders.includes(header), `no column ${header} in ${runHeaders}`);
  }
  await page.locator('[data-testid=runs-table]').scrollIntoViewIfNeeded();
  for (const key of ['psi', 'delta-psi']) {
    assert.equal(await columnInView(page, 'runs-table', key), true, `runs table at ${DESKTOP.width} px`);
  }
  assert.match(await page.locator('.lead').first().textContent(), /computed \d{4}-\d\d-\d\d \d\d:\d\d:\d\d UTC/);
  assert.ok(await page.locator('[data-testid=runs-table] tbody tr').count() >= 1);
  assert.ok(await page.locator('[data-testid=delta-psi-table] tbody tr').count() >= 3);
  const provenance = await page.locator('[data-testid=provenance]').textContent();
  assert.match(provenance, new RegExp(`Software version\\s*\\d+\\.\\d+\\.\\d+\\+`));
  assert.match(provenance, /sha-256 [0-9a-f]{16}/);
  assert.match(provenance, /by browser surveyor/);

  step(EXPECT_PLOTS ? 'the plots are shown at a readable width' : 'the API offers no plots yet, and the page says so');
  if (EXPECT_PLOTS) {
    await page.locator('[data-testid=plot-image]').first().waitFor(WAIT);
    const shown = await assertPlotsReadable(page, `evaluation at ${DESKTOP.width} px`);
    // The protocol's headings: ΔΨ is drawn, the navigation's figures are folded into one line.
    assert.equal(shown, 1);
    const caption = await page.locator('[data-testid=plot] figcaption').first().textContent();
    assert.match(caption, /^Inner accuracy angle ΔΨ per run /);
    assert.doesNotMatch(caption, /One figure|409|Conflict/);
    const folded = page.locator('[data-testid=plots-not-applicable]');
    assert.equal(await folded.count(), 1);
    assert.match(await folded.textContent(), /Heading of the plate over depth.*Horizontal track of the plate.*from the protocol/);
  } else {
    await page.locator('[data-testid=no-plots]').waitFor(WAIT);
  }
  await page.screenshot({ path: join(SHOTS, 'desktop-evaluation.png'), fullPage: true });
  await assertNoSidewaysScroll(page, 'evaluation page, desktop');

  step('downloading JSON and CSV');
  const json = await readDownload(page, () => page.click('[data-testid=download-json]'));
  const evaluation = JSON.parse(json.text);
  assert.ok(evaluation.result?.runs, `${json.name} is not an evaluation`);
  assert.match(json.name, /\.json$/);
  const csv = await readDownload(page, () => page.click('[data-testid=download-csv-summary]'));
  assert.match(csv.text.split(/\r?\n/)[0], /deviation_mgon/);
  assert.match(csv.name, /\.csv$/);
  const runsCsv = await readDownload(page, () => page.click('[data-testid=download-csv-runs]'));
  assert.match(runsCsv.text.split(/\r?\n/)[0], /^run,/);

  step('a net revision published meanwhile re-evaluates the campaign; the page shows the change');
  const revision = await fetch(`${BASE}/api/v1/nets`, {
    method: 'POST',
    headers: { Authorization: `Bearer ${env('NET_ADMIN_TOKEN')}`, 'Content-Type': 'application/json' },
    body: readFileSync(env('NET_REVISION_FILE')),
  });
  const published = await revision.text();
  assert.equal(revision.status, 201, published);
  const revisionName = JSON.parse(published).name;
  await page.goto(campaignUrl);
  await page.locator('[data-testid=evaluations] tr', { hasText: revisionName }).waitFor(WAIT);
  const rows = page.locator('[data-testid=evaluations] tbody tr');
  assert.equal(await rows.count(), 2);
  assert.match(await rows.nth(0).textContent(), /No\. 2.*current.*net revision/);
  assert.match(await rows.nth(1).textContent(), /No\. 1.*superseded/);
  await rows.nth(0).locator('[data-testid=open-evaluation]').click();
  const changes = page.locator('[data-testid=changes]');
  await changes.waitFor(WAIT);
  assert.match(await changes.textContent(), new RegExp(`Net version .+ → ${revisionName}`));
  const deltas = await page.locator('[data-testid=changes-foot-bearings] tbody tr td:nth-child(7)').allTextContents();
  assert.ok(deltas.length >= 1 && deltas.every((d) => /^−?\d+\.\d\d$/.test(d)), `Δt_u cells: ${deltas}`);
  const revised = await page.locator('[data-testid=provenance]').textContent();
  // Names first, then the distinguishing tail of the ids (UUIDv7 ids share their head).
  assert.match(revised, new RegExp(`publication of net version ${revisionName} \\(revision 2\\) …[0-9a-f]{8}, which superseded .+ \\(revision 1\\) …[0-9a-f]{8}`));
  assert.match(revised, /Supersedes\s*evaluation No\. 1 …[0-9a-f]{8}/);
  const changesCsv = await readDownload(page, () => page.click('[data-testid=download-csv-changes]'));
  assert.match(changesCsv.text.split(/\r?\n/)[0], /delta_t_u_mgon/);
  await page.screenshot({ path: join(SHOTS, 'desktop-revised-evaluation.png'), fullPage: true });
  await assertNoSidewaysScroll(page, 'revised evaluation, desktop');

  step('every campaign\'s jobs in one view, with their campaign named and the time zone');
  await page.click('#nav-jobs');
  const allJobs = page.locator('[data-testid=all-jobs]');
  await allJobs.locator('[data-testid=job][data-kind=evaluate]').first().waitFor(WAIT);
  assert.ok(await allJobs.locator('[data-testid=job-campaign]', { hasText: name }).count() >= 3,
    'the decode and both evaluations of the campaign are not listed with its name');
  assert.match(await allJobs.locator('[data-testid=job]').first().textContent(), /created \d{4}-\d\d-\d\d \d\d:\d\d:\d\d UTC/);
  await page.selectOption('[data-testid=jobs-state]', 'cancelled');
  await page.waitForFunction(() => document.querySelectorAll('[data-testid=all-jobs] [data-testid=job]').length === 0, null, WAIT);
  await page.goBack();
  await page.locator('[data-testid=evaluation-title]').waitFor(WAIT);

  step('phone size, 390 × 844: still signed in, t_u and its deviation first, nothing wider than the screen');
  const phone = await context.newPage();
  watch(phone);
  await phone.setViewportSize(PHONE);
  await phone.goto(page.url());
  await phone.locator('[data-testid=evaluation-title]').waitFor(WAIT);
  for (const testid of ['headline-t-u', 'headline-deviation']) {
    const box = await phone.locator(`[data-testid=${testid}]`).first().boundingBox();
    assert.ok(box && box.x >= 0 && box.x + box.width <= PHONE.width && box.y + box.height <= PHONE.height,
      `${testid} is not on the phone's first screen: ${JSON.stringify(box)}`);
  }
  if (EXPECT_PLOTS) {
    await phone.locator('[data-testid=plot-image]').first().waitFor(WAIT);
    await assertPlotsReadable(phone, `evaluation at ${PHONE.width} px`);
  }
  await assertNoSidewaysScroll(phone, 'evaluation page, phone');
  await phone.screenshot({ path: join(SHOTS, 'phone-evaluation.png'), fullPage: true });
  await phone.goto(campaignUrl);
  await phone.locator('[data-testid=job][data-kind=decode]').getByText(basename(env('IMU_FILE'))).waitFor(WAIT);
  await assertNoSidewaysScroll(phone, 'campaign page, phone');
  await phone.screenshot({ path: join(SHOTS, 'phone-campaign.png'), fullPage: true });
  const uploadBox = await phone.locator('[data-testid=upload-submit]').boundingBox();
  assert.ok(uploadBox && uploadBox.x >= 0 && uploadBox.x + uploadBox.width <= 390, 'the upload button is off screen');

  step('a navigated campaign: its stops\' ZUPT verdicts on the campaign page, before any evaluation is opened');
  await page.goto(campaignUrl.replace(/#.*$/, `#/campaigns/${env('NAVIGATED_CAMPAIGN')}`));
  const navigationVerdict = page.locator('[data-testid=navigation-verdict]');
  await navigationVerdict.waitFor(WAIT);
  assert.match(await navigationVerdict.textContent(), /^1 of \d+ stops failed the ZUPT test/);
  const campaignVerdicts = await page.locator('[data-testid=campaign-navigations] [data-testid=zupt-verdict]').allTextContents();
  assert.deepEqual(campaignVerdicts.filter((v) => v !== 'accepted'), ['repeat the stop'], `verdicts: ${campaignVerdicts}`);

  step('an evaluation from a navigation: the ZUPT test per stop, the rides, the position transfer');
  await page.goto(campaignUrl.replace(/#.*$/, `#/evaluations/${env('NAVIGATED_EVALUATION')}`));
  await page.locator('[data-testid=zupt-section]').waitFor(WAIT);
  const verdicts = await page.locator('[data-testid=zupt-verdict]').allTextContents();
  assert.ok(verdicts.length > 4, `only ${verdicts.length} stops`);
  assert.deepEqual(verdicts.filter((v) => v !== 'accepted'), ['repeat the stop'], `verdicts: ${verdicts}`);
  const failedStop = page.locator('[data-testid=zupt-table] tr', { hasText: 'repeat the stop' });
  assert.match(await failedStop.textContent(), /1 descent/);
  assert.equal(await page.locator('[data-testid=rides-table] tbody tr').count(), 4);
  assert.match(await page.locator('[data-testid=rides-table] tbody tr').first().textContent(), /people ride/);
  const transferRows = await page.locator('[data-testid=position-transfer-table] tbody tr').allTextContents();
  assert.equal(transferRows.length, 3, `position transfer rows: ${transferRows}`);
  assert.match(transferRows[2], /^mean/);
  const exclusions = await page.locator('[data-testid=exclusions]').textContent();
  assert.match(exclusions, /failed the ZUPT test/);
  await page.locator('[data-testid=download-csv-position_transfer]').waitFor(WAIT);
  await assertNoSidewaysScroll(page, 'navigated evaluation, desktop');
  await page.screenshot({ path: join(SHOTS, 'desktop-navigated-evaluation.png'), fullPage: true });

  step('a campaign from field files: every set of the GSI sessions with its stop, the set-up edited and saved as a new version');
  await page.goto(campaignUrl.replace(/#.*$/, `#/campaigns/${env('FIELD_CAMPAIGN')}`));
  await page.locator('[data-testid=assembly-table]').waitFor(WAIT);
  const placedBy = await page.locator('[data-testid=assigned-by]').allTextContents();
  assert.ok(placedBy.length >= 3 && placedBy.every((p) => p === 'its time word'), `placed by: ${placedBy}`);
  assert.equal(await page.locator('[data-testid=session-analysis]').count(), 2);
  assert.match(await page.locator('[data-testid=session-analysis]').first().textContent(), /with time words/);
  await page.waitForFunction(() => document.querySelector('[data-testid=setup-editor]')?.value.includes('anchor_mirror'), null, WAIT);
  const setupEditor = page.locator('[data-testid=setup-editor]');
  const edited = JSON.parse(await setupEditor.inputValue());
  const farTarget = edited.foot.far_targets[0].point;
  edited.foot.far_targets[0].point = 'NOT-IN-THE-NET';
  await setupEditor.fill(JSON.stringify(edited, null, 2));
  await page.click('[data-testid=setup-save]');
  await page.locator('[data-testid=setup-result]').getByText(/not a point of the net/).first().waitFor(WAIT);
  edited.foot.far_targets[0].point = farTarget;
  edited.notes = 'edited on the page';
  await setupEditor.fill(JSON.stringify(edited, null, 2));
  await page.click('[data-testid=setup-save]');
  // The panel is drawn again with the new version, which the campaign is evaluated with.
  await page.locator('[data-testid=setup]').getByText(/^Version 2 of .* by browser surveyor/).waitFor(WAIT);
  await page.locator('[data-testid=files] tr', { hasText: 'setup.json' }).nth(1).waitFor(WAIT);
  await page.locator('[data-testid=assembly]').getByText(/^Evaluation No\. 2:/).waitFor(WAIT);
  await assertNoSidewaysScroll(page, 'field campaign, desktop');
  await page.screenshot({ path: join(SHOTS, 'desktop-field-campaign.png'), fullPage: true });

  step('retiring a file: asked to confirm, then shown as retired with who did it');
  await page.goto(campaignUrl);
  const recordingRow = page.locator('[data-testid=files] tr', { hasText: basename(env('IMU_FILE')) });
  page.once('dialog', (dialog) => dialog.accept());
  await recordingRow.locator('[data-testid=retire-file]').click();
  await recordingRow.getByText('retired').waitFor(WAIT);
  assert.match(await recordingRow.textContent(), /by browser surveyor/);

  step('archiving the campaign: asked to confirm, then shown as archived');
  page.once('dialog', (dialog) => dialog.accept());
  await page.click('[data-testid=archive-campaign]');
  await page.locator('[data-testid=archived]').waitFor(WAIT);
  assert.match(await page.locator('[data-testid=archived]').textContent(), /by browser surveyor/);
  assert.equal(await page.locator('[data-testid=archive-campaign]').count(), 0);

  step('restoring it: in use again, offered to archive');
  await page.click('[data-testid=restore-campaign]');
  await page.locator('[data-testid=archive-campaign]').waitFor(WAIT);
  assert.equal(await page.locator('[data-testid=archived]').count(), 0);

  step('signing out forgets the token');
  await phone.click('#sign-out');
  await phone.getByRole('heading', { name: 'Sign in' }).waitFor(WAIT);
  assert.equal(await phone.evaluate(() => localStorage.getItem('bearing-transfer.token')), null);
  await phone.screenshot({ path: join(SHOTS, 'phone-sign-in.png') });

  assert.deepEqual(foreignRequests, [], 'the page asked for something not on the server');
  assert.deepEqual(problems, [], 'the page logged errors');
  step('all steps passed');
} catch (error) {
  console.error(`FAILED: ${error.stack ?? error}`);
  if (problems.length) console.error(`the page logged:\n  ${problems.join('\n  ')}`);
  for (const [i, p] of context.pages().entries()) {
    await p.screenshot({ path: join(SHOTS, `failure-${i}.png`), fullPage: true }).catch(() => {});
  }
  process.exitCode = 1;
} finally {
  await context.close();
  rmSync(userData, { recursive: true, force: true });
}

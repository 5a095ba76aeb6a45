// The inspector's views in headless Chromium (Debian's, through playwright-core), checked against
// the CLI on the same files. Run by scripts/inspect_browser_test.sh (ctest inspect_browser):
//   node inspect_browser_test.mjs GOOD_URL BROKEN_URL FORM2FIT WORK_DIR SCREENSHOT_DIR
import { execFileSync } from 'node:child_process';
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { chromium } from 'playwright-core';

const [goodUrl, brokenUrl, bin, work, shots] = process.argv.slice(2);
let failures = 0;
function check(ok, what) {
  if (ok) {
    console.log(`ok: ${what}`);
  } else {
    console.log(`FAIL: ${what}`);
    failures++;
  }
}
const near = (a, b, tol = 1e-6) => Array.isArray(a) && Array.isArray(b) && a.length === b.length && a.every((v, i) => Math.abs(v - b[i]) <= tol);
const cli = (...args) => JSON.parse(execFileSync(bin, args, { encoding: 'utf8', stdio: ['ignore', 'pipe', 'pipe'] }));

const browser = await chromium.launch({
  executablePath: process.env.FORM2FIT_CHROMIUM || '/usr/bin/chromium',
  args: ['--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync'],
});

async function openPage(url) {
  const page = await browser.newPage({ viewport: { width: 1400, height: 1000 } });
  const errors = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('requestfailed', (r) => errors.push(`request failed: ${r.url()}`));
  await page.goto(url);
  return { page, errors };
}
const idle = (page) => page.waitForFunction(() => document.getElementById('status').textContent === '', null, { timeout: 60000 });
// Client coordinates of heightmap cell rc on a grid canvas.
async function cellPoint(page, selector, rc) {
  return page.$eval(selector, (c, rc) => {
    const r = c.getBoundingClientRect();
    return { x: r.left + (rc[1] + 0.5) * r.width / c.width, y: r.top + (rc[0] + 0.5) * r.height / c.height };
  }, rc);
}

try {
  const { page, errors } = await openPage(`${goodUrl}#plan`);

  // 1. Plan: both planners' pick, place and turn equal plan --json on the same heightmap.
  await page.waitForSelector('#plan-readout-paper[data-p-rc]', { timeout: 60000 });
  await page.waitForSelector('#plan-readout-full[data-p-rc]', { timeout: 60000 });
  await idle(page);
  for (const planner of ['paper', 'full']) {
    const shown = await page.$eval(`#plan-readout-${planner}`, (e) => ({ p: JSON.parse(e.dataset.pRc), q: JSON.parse(e.dataset.qRc), theta: Number(e.dataset.theta) }));
    const plan = cli('plan', '--model', 'fruits', '--heightmap', join(work, 'scene'), '--planner', planner, '--json');
    check(near(shown.p, plan.p_rc) && near(shown.q, plan.q_rc) && Math.abs(shown.theta - plan.theta_deg) < 1e-6,
          `plan view (${planner}): p ${JSON.stringify(shown.p)} q ${JSON.stringify(shown.q)} theta ${shown.theta} = plan --json's`);
    const rows = await page.$$eval(`#plan-pairs-${planner} tr`, (r) => r.length);
    check(rows === 1 + plan.top_pairs.length, `plan view (${planner}): the top candidates' table lists ${plan.top_pairs.length} pairs`);
  }
  await page.selectOption('#plan-channel', 'depth');
  await idle(page);
  await page.fill('#plan-opacity', '80');
  await page.screenshot({ path: join(shots, 'plan.png'), fullPage: true });

  // A new scene of the simulated cell in one click (sim:SEED, the next seed each time).
  await page.click('#scene-new');
  await page.waitForFunction(() => document.getElementById('scene-id').value === 'sim:5', null, { timeout: 60000 });
  await page.waitForFunction(() => (document.getElementById('scene-desc').textContent || '').includes('seed 5'), null, { timeout: 60000 });
  await page.waitForSelector('#plan-readout-full[data-p-rc]', { timeout: 120000 });
  await idle(page);
  check((await page.$eval('#scene-desc', (e) => e.textContent)).includes('simulated cell'), 'New scene: the simulated cell at seed 5');
  await page.fill('#scene-id', 'heightmap');
  await page.click('#scene-load');
  await idle(page);

  // 2. Correspondences: a click on an object pixel names the planner's match for that pick.
  await page.click('#tabs button[data-view="correspond"]');
  await idle(page);
  const paperPlan = cli('plan', '--model', 'fruits', '--heightmap', join(work, 'scene'), '--planner', 'paper', '--json');
  const pick = paperPlan.p_rc.map(Math.floor);
  const pt = await cellPoint(page, '#corr-scene', pick);
  await page.mouse.click(pt.x, pt.y);
  await page.waitForSelector('#corr-planner-match[data-q-rc]', { timeout: 60000 });
  await idle(page);
  const match = await page.$eval('#corr-planner-match', (e) => ({ q: JSON.parse(e.dataset.qRc), rotation: Number(e.dataset.rotation) }));
  const picked = cli('plan', '--model', 'fruits', '--heightmap', join(work, 'scene'), '--planner', 'paper', '--pick', `${pick[0]},${pick[1]}`, '--json');
  check(near(match.q, picked.q_rc) && match.rotation === picked.rotation_index,
        `correspondences: the readout's match ${JSON.stringify(match.q)} rotation ${match.rotation} = plan --pick ${pick} (${JSON.stringify(picked.q_rc)}, ${picked.rotation_index})`);
  // (Equal up to the float rounding of the search's matrix products, whose shapes differ.)
  check(near(match.q, paperPlan.q_rc, 0.05) && match.rotation === paperPlan.rotation_index,
        'correspondences: at the plan\'s own pick the match is the paper planner\'s place and turn');
  const best = await page.$eval('#corr-best', (e) => e.textContent);
  check(best.startsWith('best match anywhere: rotation'), `correspondences: the best match is named ("${best.slice(0, 60)}...")`);
  // Another turn from the strip: the slider and the label follow.
  const strip = await page.$('#corr-strip');
  await strip.scrollIntoViewIfNeeded();
  const sb = await strip.boundingBox();
  await strip.click({ position: { x: sb.width * (3.5 / 20), y: sb.height / 2 } });
  check((await page.$eval('#corr-rotation', (e) => e.value)) === '3', 'correspondences: a click on the strip selects that turn');
  await page.check('#corr-tsne');
  await idle(page);
  await page.screenshot({ path: join(shots, 'correspondences.png'), fullPage: true });

  // 3. Dataset: steps through the collected sequences; data check's label quality.
  await page.click('#tabs button[data-view="dataset"]');
  await page.waitForFunction(() => (document.getElementById('data-info').textContent || '').startsWith('pick p'), null, { timeout: 60000 });
  const manifest = JSON.parse(readFileSync(join(work, 'data', 'manifest.json'), 'utf8'));
  const seqOptions = await page.$$eval('#data-seq option', (o) => o.length);
  check(seqOptions === manifest.sequences.length, `dataset: ${seqOptions} sequences listed (manifest: ${manifest.sequences.length})`);
  const first = await page.$eval('#data-desc', (e) => e.textContent);
  const step0 = JSON.parse(readFileSync(join(work, 'data', 'seq_000000', 'step_00', 'step.json'), 'utf8'));
  const info0 = await page.$eval('#data-info', (e) => e.textContent);
  check(info0.includes(`theta ${step0.action.theta_deg.toFixed(1)} deg`), 'dataset: the first step\'s turn is step.json\'s');
  await page.click('#data-next');
  await page.waitForFunction((f) => document.getElementById('data-desc').textContent !== f, first, { timeout: 30000 });
  check((await page.$eval('#data-desc', (e) => e.textContent)) !== first, 'dataset: next shows another step');
  await page.click('#data-check-run');
  await page.waitForFunction(() => (document.getElementById('data-check').textContent || '').startsWith('data check:'), null, { timeout: 120000 });
  const checkText = await page.$eval('#data-check', (e) => e.textContent);
  check(checkText.startsWith('data check: valid'), `dataset: data check reports a valid dataset ("${checkText.split('\n')[0]}")`);
  await idle(page);
  await page.screenshot({ path: join(shots, 'dataset.png'), fullPage: true });

  // 4. Evaluation: every step listed, the failure filter, a step's plan and verdict.
  await page.click('#tabs button[data-view="eval"]');
  await page.waitForFunction(() => (document.getElementById('eval-summary').textContent || '').includes('success'), null, { timeout: 60000 });
  const report = JSON.parse(readFileSync(join(work, 'eval', 'success.json'), 'utf8'));
  const allSteps = report.per_trial.reduce((n, t) => n + t.steps.length, 0);
  const failed = report.per_trial.reduce((n, t) => n + t.steps.filter((s) => s.first_placement && s.failure_mode !== 'ok').length, 0);
  check((await page.$$eval('#eval-steps tr', (r) => r.length)) === 1 + allSteps, `evaluation: all ${allSteps} steps listed`);
  await page.selectOption('#eval-filter', 'failures');
  check((await page.$$eval('#eval-steps tr', (r) => r.length)) === 1 + failed, `evaluation: the failure filter keeps the ${failed} failed first placements`);
  await page.selectOption('#eval-filter', 'all');
  await page.click('#eval-steps tr:nth-child(2)');
  await page.waitForFunction(() => (document.getElementById('eval-detail').textContent || '').startsWith('trial 0 step 0'), null, { timeout: 30000 });
  await idle(page);
  check(!(await page.$eval('#eval-plan', (e) => e.disabled)), 'evaluation: the step\'s heightmap was recorded (plan again is offered)');
  await page.screenshot({ path: join(shots, 'evaluation.png'), fullPage: true });
  await page.click('#eval-plan');
  await page.waitForSelector('#plan-readout-full[data-p-rc]', { timeout: 60000 });
  await idle(page);
  check((await page.$eval('#scene-id', (e) => e.value)) === 'eval:0:0', 'evaluation: plan again opens the step in the plan view');

  check(errors.length === 0, `no console errors on the good files${errors.length ? ': ' + errors.join(' | ') : ''}`);
  await page.close();

  // 5. Broken files: clear messages on the page, never a blank view; the server keeps serving.
  const broken = await openPage(`${brokenUrl}#plan`);
  const bp = broken.page;
  await bp.waitForFunction(() => document.getElementById('status').className === 'error', null, { timeout: 60000 });
  const planMsg = await bp.$eval('#plan-readout-full', (e) => e.textContent);
  check(planMsg.includes('heightmap_gray.png'), `broken heightmap: the plan view names the file ("${planMsg.slice(0, 100)}")`);
  await bp.click('#tabs button[data-view="dataset"]');
  await bp.waitForFunction(() => (document.getElementById('data-info').textContent || '').includes('before_gray.png'), null, { timeout: 60000 });
  check(true, `missing dataset image: "${(await bp.$eval('#data-info', (e) => e.textContent)).slice(0, 100)}"`);
  await bp.click('#tabs button[data-view="eval"]');
  await bp.waitForFunction(() => (document.getElementById('eval-summary').textContent || '').includes('success.json'), null, { timeout: 60000 });
  check(true, `corrupt report: "${(await bp.$eval('#eval-summary', (e) => e.textContent)).slice(0, 100)}"`);
  await bp.screenshot({ path: join(shots, 'broken.png'), fullPage: true });
  const status = await bp.evaluate(async () => (await fetch('/api/status')).status);
  check(status === 200, 'the server answers after the errors');
  await bp.close();
} catch (e) {
  console.log(`FAIL: ${e.stack || e}`);
  failures++;
} finally {
  await browser.close();
}
process.exit(failures ? 1 : 0);

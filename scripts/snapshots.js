// Renders frames of a Meshcat replay (a run's replay.html) to PNG in headless Chromium:
//   node scripts/snapshots.js REPLAY.html OUT_PREFIX '[{"t": 3.6, "camera": [x, y, z], "target": [x, y, z]}, ...]'
// Camera and target in the world frame (z up) [m]; t in simulated seconds. Writes
// OUT_PREFIX_<i>.png. Needs playwright-core (npm install playwright-core) and a Chromium
// (apt-get install chromium; CHROMIUM=/path overrides /usr/bin/chromium).
const { chromium } = require('playwright-core');

(async () => {
  const [,, html, prefix, shotsJson] = process.argv;
  const shots = JSON.parse(shotsJson);
  const browser = await chromium.launch({
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    args: ['--no-sandbox', '--use-gl=angle', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
  });
  const page = await browser.newPage({ viewport: { width: 640, height: 720 } });
  await page.goto('file://' + require('path').resolve(html));
  await page.waitForFunction(() => typeof viewer !== 'undefined' && viewer.animator.actions.length > 0,
                             null, { timeout: 60000 });
  // The panel of controls is not part of the figure.
  await page.evaluate(() => { viewer.gui.domElement.style.display = 'none'; });
  for (let i = 0; i < shots.length; i++) {
    await page.evaluate((s) => {
      // Meshcat's three.js scene is y-up: world (x, y, z) is (x, z, -y) there.
      const w = (p) => [p[0], p[2], -p[1]];
      const c = w(s.camera), g = w(s.target);
      viewer.camera.position.set(c[0], c[1], c[2]);
      viewer.controls.target.set(g[0], g[1], g[2]);
      viewer.controls.update();
      const a = viewer.animator;
      a.play(); a.pause(); a.seek(s.t);
    }, shots[i]);
    await page.waitForTimeout(500);
    await page.screenshot({ path: `${prefix}_${i}.png` });
  }
  await browser.close();
})().catch((e) => { console.error(e.message); process.exit(1); });

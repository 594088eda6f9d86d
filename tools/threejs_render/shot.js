// Screenshot of index.html in headless Chromium once the page says "done" (puppeteer-core).
// Usage: node shot.js URL OUT.png SIZE   (PUPPETEER_DIR: where puppeteer-core is installed)
const path = require("path");
const dir = process.env.PUPPETEER_DIR || path.join(__dirname, "..", "..", ".node");
const puppeteer = require(path.join(dir, "node_modules", "puppeteer-core"));
(async () => {
  const [url, out, size] = process.argv.slice(2);
  const browser = await puppeteer.launch({
    executablePath: process.env.CHROMIUM || "/usr/bin/chromium", headless: true,
    args: ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"],
  });
  try {
    const page = await browser.newPage();
    await page.setViewport({ width: Number(size), height: Number(size) });
    page.on("console", (m) => process.stderr.write("page: " + m.text() + "\n"));
    await page.goto(url);
    await page.waitForFunction(() => document.title.startsWith("done") || document.title.startsWith("error"),
                               { timeout: 120000 });
    const title = await page.title();
    if (title.startsWith("error")) throw new Error(title);
    await page.screenshot({ path: out });
    process.stdout.write(title + "\n");
  } finally { await browser.close(); }
})().catch((e) => { process.stderr.write(String(e) + "\n"); process.exit(1); });

// Every help-text link into the served model description (`/docs/model#id`, made by
// `docLink('id')` in web/lib/dom.js or written out in a page) points at an id that
// web/docs/model.html has; the page's own in-page links resolve too. Reads the sources,
// so a link on a page no browser test opens is checked as well.
import assert from 'node:assert/strict';
import { readFileSync, readdirSync, statSync } from 'node:fs';
import { join, relative } from 'node:path';
import { test } from 'node:test';
import { fileURLToPath } from 'node:url';

const web = fileURLToPath(new URL('../../../web/', import.meta.url));
const docs = readFileSync(join(web, 'docs/model.html'), 'utf8');

function sources(dir) {
  const out = [];
  for (const name of readdirSync(dir)) {
    const path = join(dir, name);
    if (name === 'vendor') continue;
    if (statSync(path).isDirectory()) out.push(...sources(path));
    else if (/\.(js|mjs|html)$/.test(name)) out.push(path);
  }
  return out;
}

function idsOf(html) {
  const ids = [...html.matchAll(/\sid="([^"]+)"/g)].map((m) => m[1]);
  return { ids: new Set(ids), duplicates: ids.filter((id, i) => ids.indexOf(id) !== i) };
}

/** The anchors a source links to: `/docs/model#id` written out, and `docLink('id', …)`
 * calls; `unchecked` lists calls whose section is not a string literal. */
function linksIn(text) {
  const anchors = [...text.matchAll(/\/docs\/model#([\w-]+)/g)].map((m) => m[1]);
  const unchecked = [];
  for (const m of text.matchAll(/\bdocLink\(\s*([^,)]*)/g)) {
    if (/function\s*$/.test(text.slice(Math.max(0, m.index - 12), m.index))) continue; // the definition
    const arg = m[1].trim();
    const literal = arg.match(/^(['"])([\w-]+)\1$/);
    if (literal) anchors.push(literal[2]);
    else unchecked.push(arg);
  }
  return { anchors, unchecked };
}

test('every link into /docs/model names an anchor the page has', () => {
  const { ids, duplicates } = idsOf(docs);
  assert.deepEqual(duplicates, [], 'ids are unique in model.html');
  const links = [];
  for (const file of sources(web)) {
    const text = readFileSync(file, 'utf8');
    const where = relative(web, file);
    if (where === 'lib/dom.js') {
      // The helper itself builds `/docs/model#${section}`; its callers are checked.
      assert.match(text, /href: `\/docs\/model#\$\{section\}`/);
    }
    const { anchors, unchecked } = linksIn(text);
    assert.deepEqual(unchecked, [], `${where}: docLink must name its section as a string literal so it can be checked`);
    for (const id of anchors) links.push([where, id]);
  }
  // The dashboard links from the run form, run, validation, calibration and decision
  // pages; an empty list would mean the patterns no longer match the code.
  const files = new Set(links.map(([f]) => f));
  for (const page of ['pages/new.js', 'pages/run.js', 'pages/validation.js', 'pages/calibration.js', 'pages/decision.js']) {
    assert.ok(files.has(page), `${page} links to the model description`);
  }
  const missing = links.filter(([, id]) => !ids.has(id)).map(([f, id]) => `${f}: #${id}`);
  assert.deepEqual(missing, [], 'links to anchors model.html lacks');
});

test('the model page\'s own links and its table of contents resolve', () => {
  const { ids } = idsOf(docs);
  const hrefs = [...docs.matchAll(/href="#([^"]+)"/g)].map((m) => m[1]);
  assert.ok(hrefs.length >= 9, 'a table of contents');
  for (const id of hrefs) assert.ok(ids.has(id), `#${id}`);
  // Each entry of the contents opens a section, not just any element.
  const toc = docs.slice(docs.indexOf('class="docs-toc"'), docs.indexOf('</nav>', docs.indexOf('class="docs-toc"')));
  for (const m of toc.matchAll(/href="#([^"]+)"/g)) assert.match(docs, new RegExp(`<section id="${m[1]}"`), m[1]);
});

test('the check finds a link to a missing anchor and a section it cannot read', () => {
  const { ids } = idsOf(docs);
  const text = "a = docLink('no-such-section', 'model'); b = docLink(\"friction\"); c = docLink(name); d = '<a href=\"/docs/model#frames\">';\nexport function docLink(section) {}";
  const { anchors, unchecked } = linksIn(text);
  assert.deepEqual(anchors.sort(), ['frames', 'friction', 'no-such-section']);
  assert.deepEqual(anchors.filter((id) => !ids.has(id)), ['no-such-section']);
  assert.deepEqual(unchecked, ['name']);
});

// A mode plan (`POST /api/mode-plans`, paper B's fuzzy choice per segment, MODEL.md 8)
// drawn as tables: each segment's figures in both modes, the fuzzy inputs and outputs, the
// chosen mode with why (issue 29 item 8), and the pure and mixed plans' totals. Used by the
// decision page and by a stored plan's own page.
import { h } from './dom.js';
import { formatChange, formatNumber, shortId } from './format.js';

const DECIMALS = 3;

/**
 * Why a segment got its mode, in words: which criterion decided (the input whose grade set
 * the deciding rule's strength, with that grade), from the server's `reason`; plans stored
 * before reasons existed say so.
 */
/** A choice worse on both figures, in words: how much the other mode saves. */
export function worseWords(segment) {
  const other = segment.mode === 'omni' ? 'differential' : 'omni';
  const a = segment[segment.mode];
  const b = segment[other];
  const less = (x, y) => formatNumber(((y - x) / y) * 100, 3);
  return `${other} would use ${less(b.energy_j, a.energy_j)} % less energy and ${less(b.duration_s, a.duration_s)} % less time here.`;
}

export function reasonWords(segment) {
  const r = segment.reason;
  if (!r) return 'not recorded (a plan stored before reasons were given)';
  const by = (r.decided_by || []).join(' and ') || 'its rules';
  const rule = r.deciding_rule;
  const head = rule ? `${by} decided: rule ${rule.id} (${rule.clauses.join(', ')} → ${rule.favours}) at ${formatNumber(rule.strength, 2)}`
    : by === 'cost' ? 'undecided by the rules: the mode of lower cost' : `${by} decided`;
  const against = r.strongest_against ? `; for ${r.strongest_against.favours}: rule ${r.strongest_against.id} at ${formatNumber(r.strongest_against.strength, 2)}`
    : rule ? `; no rule for the other mode fired` : '';
  // The memberships of every input: what the rules read from the segment's figures.
  const grades = Object.entries(r.memberships || {}).map(([input, terms]) =>
    `${input} ${formatNumber(segment.inputs?.[input], 3)} (${Object.entries(terms).map(([t, g]) => `${t} ${formatNumber(g, 2)}`).join(', ')})`);
  return `${head}${against}.${grades.length ? ` Memberships: ${grades.join('; ')}.` : ''}`;
}

/** The mode plan: per-segment table and the three plans' totals. */
export function planView(plan) {
  const segRows = (plan.segments || []).map((s) => h('tr', { dataset: { segment: s.segment, mode: s.mode } },
    h('td', {}, String(s.segment + 1)),
    h('td', {}, formatNumber(s.omni.energy_j, 4)), h('td', {}, formatNumber(s.omni.duration_s, 4)), h('td', {}, formatNumber(s.omni.cost, 5)),
    h('td', {}, formatNumber(s.differential.energy_j, 4)), h('td', {}, formatNumber(s.differential.duration_s, 4)), h('td', {}, formatNumber(s.differential.cost, 5)),
    h('td', {}, formatNumber(s.inputs.energy, 3)), h('td', {}, formatNumber(s.inputs.time, 3)),
    h('td', {}, s.decision.omni_drive == null ? 'no rule fired' : s.decision.omni_drive.toFixed(DECIMALS)),
    h('td', {}, s.decision.differential_drive == null ? 'no rule fired' : s.decision.differential_drive.toFixed(DECIMALS)),
    h('td', { class: 'left' }, s.decision.recommendation),
    h('th', { scope: 'row', class: 'left' }, h('span', { class: `decision-mode mode-${s.mode}` }, s.mode),
      s.reason?.worse_on_both ? h('span', { class: 'worse-both', title: 'This mode uses more energy and more time than the other on this segment', 'aria-label': 'uses more energy and more time than the other mode' }, ' ⚠') : null)));
  // Why each segment got its mode, under the table: a sentence each reads whole at any width.
  const reasons = h('ol', { class: 'decision-reasons', id: 'decision-plan-reasons', 'aria-label': 'Why each segment got its mode' },
    (plan.segments || []).map((s) => h('li', { dataset: { segment: s.segment, decidedBy: (s.reason?.decided_by || []).join(',') }, class: s.reason?.worse_on_both ? 'worse-both-reason' : null },
      h('strong', {}, `Segment ${s.segment + 1}, ${s.mode}: `), reasonWords(s),
      s.reason?.worse_on_both ? h('span', { class: 'worse-both' }, ` ⚠ ${worseWords(s)}`) : null)));
  const plans = plan.plans || {};
  const planRows = ['differential', 'omni', 'mixed'].filter((k) => plans[k]).map((k) => h('tr', { dataset: { plan: k, cost: plans[k].cost } },
    h('th', { scope: 'row', class: 'left' }, k === 'mixed' ? 'mixed (planned)' : `pure ${k}`),
    h('td', {}, h('strong', {}, formatNumber(plans[k].cost, 5))),
    h('td', {}, formatNumber(plans[k].energy_j, 4)),
    h('td', {}, formatNumber(plans[k].duration_s, 4)),
    h('td', {}, formatNumber(plans[k].mean_power_w, 4))));
  const red = plan.mixed_reduction_pct || {};
  return h('div', {},
    h('div', { class: 'decision-scroll' }, h('table', { class: 'data decision-plan-segments', id: 'decision-plan-segments' },
      h('caption', {}, `Segments and the mode chosen for each (plan ${plan.id ? shortId(plan.id) : ''})`),
      h('thead', {},
        h('tr', {}, h('th', { scope: 'col' }, ''), h('th', { scope: 'colgroup', colspan: 3 }, 'omni'), h('th', { scope: 'colgroup', colspan: 3 }, 'differential'),
          h('th', { scope: 'colgroup', colspan: 2 }, 'fuzzy inputs (omni / max)'), h('th', { scope: 'colgroup', colspan: 4 }, 'decision')),
        h('tr', {}, ['Segment', 'Energy [J]', 'Time [s]', 'Cost', 'Energy [J]', 'Time [s]', 'Cost', 'energy [0–1]', 'time [0–1]', 'omni drive [0–1]', 'differential drive [0–1]', 'Recommendation', 'Mode']
          .map((label, k) => h('th', { scope: 'col', class: k >= 11 ? 'left' : null }, label)))),
      h('tbody', {}, segRows))),
    h('h3', {}, 'Why each segment got its mode'), reasons,
    h('table', { class: 'data decision-plan-totals', id: 'decision-plan-totals' },
      h('caption', {}, 'Total cost of the plans'),
      h('thead', {}, h('tr', {}, ['Plan', 'Cost [weighted]', 'Energy [J]', 'Time [s]', 'Mean power [W]'].map((label, k) => h('th', { scope: 'col', class: k === 0 ? 'left' : null }, label)))),
      h('tbody', {}, planRows)),
    h('p', { class: 'decision-verdict' }, `The mixed plan costs ${formatChange(-red.vs_differential)} against pure differential and ${formatChange(-red.vs_omni)} against pure omni.`),
    (plan.warnings || []).length ? h('ul', { class: 'warnings' }, plan.warnings.map((w) => h('li', {}, w))) : null);
}

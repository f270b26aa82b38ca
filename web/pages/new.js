// Placeholder until this page is written: says so instead of pretending.
import { emptyState } from '../lib/dom.js';

export const name = 'new';

export default async function render(main) {
  main.append(emptyState('This page is being built.'));
}

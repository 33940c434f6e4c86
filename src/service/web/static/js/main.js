// The page's entry point: a small hash router (#/, #/campaigns/ID, #/evaluations/ID, #/jobs) and
// the header's sign-in state. Each view renders into <main> and returns a function that
// stops whatever it keeps running (job polling), called when the user navigates away.

import { UNAUTHENTICATED } from './api.js';
import { h, replace } from './dom.js';
import { remembered, signOut, token } from './session.js';
import { signInView } from './views/signin.js';
import { campaignsView } from './views/campaigns.js';
import { campaignView } from './views/campaign.js';
import { evaluationView } from './views/evaluation.js';
import { jobsView } from './views/jobs.js';

const main = document.getElementById('main');
let stopCurrent = () => {};
let signInNotice = null;

const routes = [
  [/^#?\/?$/, () => campaignsView],
  [/^#\/campaigns\/([0-9a-fA-F-]{36})$/, () => campaignView],
  [/^#\/evaluations\/([0-9a-fA-F-]{36})$/, () => evaluationView],
  [/^#\/jobs$/, () => jobsView],
];

function updateHeader() {
  const signedIn = Boolean(token());
  document.getElementById('nav-campaigns').hidden = !signedIn;
  document.getElementById('nav-jobs').hidden = !signedIn;
  document.getElementById('sign-out').hidden = !signedIn;
  const who = document.getElementById('who');
  who.hidden = !signedIn;
  who.textContent = signedIn ? (remembered() ? 'Signed in on this device' : 'Signed in for this tab') : '';
}

function render() {
  stopCurrent();
  stopCurrent = () => {};
  updateHeader();
  const container = h('div', { class: 'view' });
  replace(main, container);
  if (!token()) {
    const notice = signInNotice;
    signInNotice = null;
    stopCurrent = signInView(container, { notice, onSignedIn: render }) ?? (() => {});
    return;
  }
  const hash = window.location.hash;
  for (const [pattern, view] of routes) {
    const match = pattern.exec(hash);
    if (match) {
      stopCurrent = view()(container, ...match.slice(1)) ?? (() => {});
      return;
    }
  }
  replace(container, h('section', { class: 'card' },
    h('h1', {}, 'Not found'),
    h('p', {}, 'There is nothing at this address. ', h('a', { href: '#/' }, 'Back to the campaigns'), '.')));
}

document.getElementById('sign-out').addEventListener('click', () => {
  signOut();
  window.location.hash = '#/';
  render();
});

window.addEventListener(UNAUTHENTICATED, (e) => {
  if (!token()) return;
  signOut();
  signInNotice = e.detail;
  render();
});

window.addEventListener('hashchange', () => {
  render();
  main.focus({ preventScroll: true });
  window.scrollTo(0, 0);
});

render();

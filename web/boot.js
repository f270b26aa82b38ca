// Starts a run page's first requests while the dashboard's modules load (issue 15: the run
// page drawn in 0.5 s; the modules take ~0.2 s to arrive and compile, and the requests
// waited for them). A classic script, run as soon as it is parsed: the run, and once it is
// known to be done its two series requests at the budget of the width the plots will have
// (the plots' shared window, and the energy curve's `t_s,e_j`). pages/run.js takes an
// answer only if it is the one it would ask for, and asks itself otherwise (an error, a
// 401 before a token is given, another width). Nothing here changes what is drawn.
(function () {
  'use strict';
  var match = /^#\/runs\/([^/?]+)$/.exec(location.hash);
  if (!match || !window.fetch) return;
  var url = '/api/runs/' + encodeURIComponent(decodeURIComponent(match[1]));
  function get(u) {
    return fetch(u, { headers: { Accept: 'application/json' } }).then(function (res) {
      if (!res.ok) throw new Error('HTTP ' + res.status);
      return res.json();
    });
  }
  // main's content box (style.css: max-width 1280px, padding 1.5rem each side, border-box)
  // less a plot's inset (pages/run.js PLOT_INSET_PX); pointBudget as lib/series.js.
  var rem = 16; // style.css :root
  var widthPx = Math.floor(Math.min(document.documentElement.clientWidth, 1280) - 3 * rem) - 26;
  var points = Math.max(200, Math.min(8000, Math.round(widthPx * 2)));
  var prefetch = { url: url, run: get(url), shared: null, energy: null };
  prefetch.requests = prefetch.run.then(function (run) {
    if (run.status !== 'done' || !run.summary) return;
    var series = url + '/series?format=json&max_points=' + points;
    prefetch.shared = { maxPoints: points, promise: get(series) };
    prefetch.shared.promise.catch(function () {});
    prefetch.energy = { maxPoints: points, promise: get(series + '&columns=t_s,e_j') };
    prefetch.energy.promise.catch(function () {});
  });
  prefetch.run.catch(function () {});
  prefetch.requests.catch(function () {});
  window.omnisimPrefetch = prefetch;
})();

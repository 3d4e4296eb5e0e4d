/* The report's pages: overview and library map, sequence table, pair view.
 *
 * Data arrive as scripts that call WTSJ.library(...), WTSJ.tile(key, pairs) and
 * WTSJ.featured(...): classic scripts load from file:// where fetch() would be refused.
 * A tile holds [a, b, rows] per pair (a < b, sequence numbers), rows flat in groups of
 * library.row_fields: a_start, a_end, b_start, b_end, family, representative.
 */
"use strict";

const WTSJ = (() => {
  let library = null;
  const tiles = {};
  const featured = {};
  const pending = {};
  const PAGE_ROWS = 1000;

  function el(tag, attrs = {}, text = null) {
    const node = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, v);
    if (text !== null) node.textContent = text;
    return node;
  }

  function loadScript(src) {
    if (!pending[src]) {
      pending[src] = new Promise((resolve, reject) => {
        const script = el("script", {src});
        script.onload = resolve;
        script.onerror = () => reject(new Error("cannot read " + src));
        document.body.appendChild(script);
      });
    }
    return pending[src];
  }

  const param = (name) => new URLSearchParams(window.location.search).get(name);
  const seqLink = (i) => "seq.html?s=" + i;
  const pairLink = (i, j) => "pair.html?a=" + Math.min(i, j) + "&b=" + Math.max(i, j);
  const seconds = (frames) => (frames / library.params.frame_rate).toFixed(3);
  const fps = (rate) => Number(rate.toFixed(3)) + " fps";
  const familyColor = (f) => library.family_colors[f % library.family_colors.length];

  // numpy.rint: round half to even.
  function rint(x) {
    const r = Math.round(x);
    return (Math.abs(x % 1) === 0.5 && r % 2 !== 0) ? r - 1 : r;
  }

  // The file's own frame of a library frame (wtsj_core.mocap.source_frames).
  function fileFrame(seq, frame) {
    const scaled = rint(frame * seq.file_ratio);
    return seq.file_last === null ? Math.max(scaled, 0) : Math.min(Math.max(scaled, 0), seq.file_last);
  }

  function tileKey(i, j) {
    const side = library.tile_side;
    return Math.floor(Math.min(i, j) / side) + "-" + Math.floor(Math.max(i, j) / side);
  }

  function loadTiles(keys) {
    return Promise.all([...new Set(keys)].map((k) => loadScript("data/tiles/" + k + ".js")));
  }

  function pairRows(i, j) {
    const a = Math.min(i, j), b = Math.max(i, j);
    for (const [pa, pb, rows] of tiles[tileKey(a, b)] || []) if (pa === a && pb === b) return rows;
    return [];
  }

  // Query-side rows of sequence q, as `wtsj query --format json` gives them.
  function queryRows(q, partners) {
    const out = [];
    const query = library.sequences[q];
    for (const p of partners) {
      const rows = pairRows(q, p);
      const other = library.sequences[p];
      const qFirst = q < p;
      for (let k = 0; k < rows.length; k += 6) {
        const [qs, qe, ss, se] = qFirst ? [rows[k], rows[k + 1], rows[k + 2], rows[k + 3]]
                                        : [rows[k + 2], rows[k + 3], rows[k], rows[k + 1]];
        const qLen = qe - qs + 1, sLen = se - ss + 1;
        out.push({
          seq: other.id, query_start: qs, query_end: qe, seq_start: ss, seq_end: se,
          score: Math.min(qLen, sLen), time_scale: qLen / sLen, family: rows[k + 4],
          representative: rows[k + 5] === 1,
          query_file_start: fileFrame(query, qs), query_file_end: fileFrame(query, qe),
          seq_file_start: fileFrame(other, ss), seq_file_end: fileFrame(other, se), partner: p,
        });
      }
    }
    const keys = ["seq", "query_start", "query_end", "seq_start", "seq_end"];
    out.sort((x, y) => {
      for (const k of keys) if (x[k] !== y[k]) return x[k] < y[k] ? -1 : 1;
      return 0;
    });
    return out;
  }

  function partnersOf(q) {
    const pairs = library.pairs, partners = [];
    for (let k = 0; k < pairs.a.length; k++) {
      if (pairs.a[k] === q) partners.push(pairs.b[k]);
      else if (pairs.b[k] === q) partners.push(pairs.a[k]);
    }
    return partners;
  }

  function facts(table, entries) {
    table.replaceChildren();
    for (const [name, value] of entries) {
      const row = el("tr");
      row.append(el("th", {}, name), el("td", {}, value === null || value === undefined ? "n/a" : String(value)));
      table.append(row);
    }
  }

  function fillTable(table, header, rows) {
    const head = el("tr");
    header.forEach((h) => head.append(el("th", {}, h)));
    table.tHead.replaceChildren(head);
    const body = table.tBodies[0];
    body.replaceChildren();
    for (const cells of rows) {
      const row = el("tr");
      for (const cell of cells) {
        const td = el("td");
        if (cell instanceof Node) td.append(cell); else td.textContent = cell;
        row.append(td);
      }
      body.append(row);
    }
  }

  function link(href, text) { return el("a", {href}, text); }
  const count = (n) => (n === null || n === undefined) ? "n/a" : Number(n).toLocaleString("en-US");

  /* ---- search box (every page) ---- */
  function setUpSearch() {
    const list = document.getElementById("sequence-ids");
    const byId = new Map();
    for (const s of library.sequences) {
      byId.set(s.id, s.index);
      list.append(el("option", {value: s.id}));
    }
    document.getElementById("search").addEventListener("submit", (event) => {
      event.preventDefault();
      const text = document.getElementById("search-box").value.trim();
      const message = document.getElementById("search-message");
      let found = byId.has(text) ? [byId.get(text)] : [];
      if (!found.length && text) {
        found = library.sequences.filter((s) => s.id === text || s.id.endsWith("/" + text) || s.id.includes(text))
          .map((s) => s.index);
      }
      if (found.length === 1) window.location.href = seqLink(found[0]);
      else message.textContent = found.length ? found.length + " sequences match; give more of the id" : "no sequence " + JSON.stringify(text);
    });
  }

  /* ---- index page ---- */
  function showIndex() {
    const run = library.run, p = library.params;
    document.getElementById("heading").textContent =
      "Library: " + library.sequences.length + " sequences, " + library.pairs.a.length + " connectable pairs";
    facts(document.getElementById("run-facts"), [
      ["run", run.run_id], ["finished (UTC)", run.finished_at], ["library", run.library], ["eps", p.eps],
      ["l (frames)", p.l + " (" + seconds(p.l) + " s)"], ["delta", p.delta], ["method", p.method],
      ["library frame rate", fps(p.frame_rate)], ["seconds", run.seconds === null ? null : run.seconds.toFixed(1)],
      ["earlier runs of these parameters", library.earlier_runs],
    ]);
    facts(document.getElementById("pruning"), [
      ["pairs considered", count(run.pairs_considered)], ["after the grid join", count(run.pairs_after_grid)],
      ["after the block filter", count(run.pairs_after_filter)], ["refined", count(run.pairs_refined)],
      ["connectable", count(run.connectable_pairs)], ["connections", count(run.connections)],
    ]);
    facts(document.getElementById("stages"), run.stages.map((s) => [s.stage, s.seconds.toFixed(1) + " s, " +
      count(s.rows_in) + " in, " + count(s.rows_out) + " out"]));
    const rates = {}, rigs = {}, formats = {};
    for (const s of library.sequences) {
      rates[fps(s.source_frame_rate)] = (rates[fps(s.source_frame_rate)] || 0) + 1;
      rigs[s.rig] = (rigs[s.rig] || 0) + 1;
      formats[s.format] = (formats[s.format] || 0) + 1;
    }
    const list = (o) => Object.entries(o).map(([k, v]) => k + " (" + v + ")").join(", ");
    const total = library.sequences.reduce((t, s) => t + s.seconds, 0);
    facts(document.getElementById("library-facts"), [
      ["sequences", library.sequences.length], ["recorded time", (total / 60).toFixed(1) + " min"],
      ["source frame rates", list(rates)], ["rigs", list(rigs)], ["formats", list(formats)],
      ["quarantined", library.quarantined.length],
    ]);
    drawMap();
    const featuredList = document.getElementById("featured-list");
    for (const key of Object.keys(library.featured)) {
      const [a, b] = key.split("-").map(Number);
      const item = el("li");
      item.append(link(pairLink(a, b), library.sequences[a].id + " × " + library.sequences[b].id));
      featuredList.append(item);
    }
    const sequenceRows = () => {
      const text = document.getElementById("sequence-filter").value.trim().toLowerCase();
      const chosen = library.sequences.filter((s) => !text || (s.id + " " + s.rig + " " + s.format).toLowerCase().includes(text));
      const degree = new Map();
      library.pairs.a.forEach((a, k) => {
        degree.set(a, (degree.get(a) || 0) + 1);
        degree.set(library.pairs.b[k], (degree.get(library.pairs.b[k]) || 0) + 1);
      });
      fillTable(document.getElementById("sequences"),
        ["sequence", "frames", "seconds", "source rate", "source frames", "format", "rig", "connectable sequences"],
        chosen.slice(0, PAGE_ROWS).map((s) => [link(seqLink(s.index), s.id), String(s.frames), s.seconds.toFixed(2),
          fps(s.source_frame_rate), s.source_frames === null ? "n/a" : String(s.source_frames), s.format, s.rig,
          String(degree.get(s.index) || 0)]));
    };
    document.getElementById("sequence-filter").addEventListener("input", sequenceRows);
    sequenceRows();
    fillTable(document.getElementById("quarantined"), ["sequence", "status", "reason", "file"],
      library.quarantined.map((q) => [q.id, q.status, q.error, q.source]));
  }

  // The map: ImageData at one pixel per pair, scaled up without smoothing.
  function drawMap() {
    const n = library.sequences.length, order = library.order, pairs = library.pairs;
    const canvas = document.getElementById("library-map");
    const size = Math.max(300, Math.min(900, Math.max(n, 8) * Math.max(1, Math.floor(600 / Math.max(n, 1)))));
    canvas.width = size; canvas.height = size;
    const context = canvas.getContext("2d");
    context.fillStyle = "#f4f4f4";
    context.fillRect(0, 0, size, size);
    if (!n) return;
    const position = new Int32Array(n);
    order.forEach((s, k) => { position[s] = k; });
    const cell = new Map();
    let most = 1;
    for (let k = 0; k < pairs.a.length; k++) {
      most = Math.max(most, pairs.connections[k]);
      cell.set(position[pairs.a[k]] * n + position[pairs.b[k]], k);
      cell.set(position[pairs.b[k]] * n + position[pairs.a[k]], k);
    }
    const picture = document.createElement("canvas");
    picture.width = n; picture.height = n;
    const pictureContext = picture.getContext("2d");
    const image = pictureContext.createImageData(n, n);
    for (let k = 0; k < n * n; k++) { image.data[4 * k + 3] = 255; image.data.fill(244, 4 * k, 4 * k + 3); }
    for (const [index, k] of cell) {
      const [r, g, b] = ramp(Math.log1p(pairs.connections[k]) / Math.log1p(most));
      image.data.set([r, g, b, 255], 4 * index);
    }
    pictureContext.putImageData(image, 0, 0);
    context.imageSmoothingEnabled = false;
    context.drawImage(picture, 0, 0, size, size);
    const tip = document.getElementById("map-tip");
    const at = (event) => {
      const [row, col] = cellUnder(canvas, event, n);
      return row === null ? null : {row, col, k: cell.get(row * n + col)};
    };
    const lens = document.getElementById("map-lens");
    const lensContext = lens.getContext("2d");
    const LENS_CELLS = 24;  // the lens shows this many sequences a side around the pointer
    const drawLens = (row, col) => {
      const first = (k) => Math.min(Math.max(k - LENS_CELLS / 2, 0), Math.max(n - LENS_CELLS, 0));
      const r0 = first(row), c0 = first(col), cells = Math.min(LENS_CELLS, n), side = lens.width / cells;
      lensContext.imageSmoothingEnabled = false;
      lensContext.fillStyle = "#f4f4f4";
      lensContext.fillRect(0, 0, lens.width, lens.height);
      lensContext.drawImage(picture, c0, r0, cells, cells, 0, 0, lens.width, lens.height);
      lensContext.strokeStyle = "#e4002b";
      lensContext.lineWidth = 2;
      lensContext.strokeRect((col - c0) * side, (row - r0) * side, side, side);
      lens.dataset.origin = r0 + "," + c0 + "," + cells;
    };
    lens.addEventListener("click", (event) => {  // a click in the lens opens the pair under it
      if (!lens.dataset.origin) return;
      const [r0, c0, cells] = lens.dataset.origin.split(",").map(Number);
      const [lensRow, lensCol] = cellUnder(lens, event, cells);
      if (lensRow === null) return;
      const row = r0 + lensRow, col = c0 + lensCol;
      const k = cell.get(row * n + col);
      if (k !== undefined) window.location.href = pairLink(order[row], order[col]);
    });
    canvas.addEventListener("mousemove", (event) => {
      const hit = at(event);
      if (!hit) { tip.hidden = true; return; }
      drawLens(hit.row, hit.col);
      const a = library.sequences[order[hit.row]], b = library.sequences[order[hit.col]];
      tip.textContent = a.id + " × " + b.id + ": " + (hit.k === undefined ? "no connection" :
        pairs.connections[hit.k] + " connections, " + pairs.families[hit.k] + " families, longest " +
        seconds(pairs.score[hit.k]) + " s");
      tip.hidden = false;
      tip.style.left = (event.offsetX + 14) + "px";
      tip.style.top = (event.offsetY + 14) + "px";
    });
    canvas.addEventListener("mouseleave", () => { tip.hidden = true; });
    canvas.addEventListener("click", (event) => {
      const hit = at(event);
      if (hit && hit.k !== undefined) window.location.href = pairLink(order[hit.row], order[hit.col]);
    });
    document.getElementById("map-legend").textContent = "Colour: log(1 + connections), from 1 (dark) to " +
      most + " (bright). Grey: no connection. " + n + " × " + n + " sequences; the lens beside the map " +
      "enlarges the cells around the pointer.";
  }

  // The cell of an n x n grid drawn over a canvas's content box under the pointer: [row, col],
  // or [null, null] outside. From the event's client position and the box's geometry (offsetX/Y
  // are rounded to whole pixels, which is a whole cell on a map of a cell per pixel).
  function cellUnder(canvas, event, n) {
    const box = canvas.getBoundingClientRect();
    const x = (event.clientX - box.left - canvas.clientLeft) / canvas.clientWidth;
    const y = (event.clientY - box.top - canvas.clientTop) / canvas.clientHeight;
    if (x < 0 || y < 0 || x >= 1 || y >= 1) return [null, null];
    return [Math.floor(y * n), Math.floor(x * n)];
  }

  // A dark-blue to yellow ramp (viridis-like), t in [0, 1].
  function ramp(t) {
    const stops = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];
    const x = Math.min(Math.max(t, 0), 1) * (stops.length - 1), i = Math.min(Math.floor(x), stops.length - 2);
    const f = x - i;
    return stops[i].map((v, c) => Math.round(v + f * (stops[i + 1][c] - v)));
  }

  /* ---- sequence page ---- */
  function showSequence() {
    const q = Number(param("s"));
    const query = library.sequences[q];
    if (!query) { document.getElementById("heading").textContent = "No such sequence"; return; }
    document.title = query.id + " - WTSJ report";
    document.getElementById("heading").textContent = query.id;
    document.getElementById("sequence-facts").textContent = query.frames + " frames (" + query.seconds.toFixed(2) +
      " s at " + fps(library.params.frame_rate) + "); file " + query.source + " at " + fps(query.source_frame_rate) +
      "; " + query.rig;
    const partners = partnersOf(q);
    loadTiles(partners.map((p) => tileKey(q, p))).then(() => {
      const rows = queryRows(q, partners);
      state.rows = rows;
      const table = document.getElementById("connections");
      const columns = [
        ["sequence", (r) => link(pairLink(q, r.partner), r.seq), "seq"],
        ["subseq. in query", (r) => "[" + r.query_start + ":" + r.query_end + "]", "query_start"],
        ["subseq. in seq.", (r) => "[" + r.seq_start + ":" + r.seq_end + "]", "seq_start"],
        ["query seconds", (r) => seconds(r.query_start) + "–" + seconds(r.query_end), "query_start"],
        ["seq. seconds", (r) => seconds(r.seq_start) + "–" + seconds(r.seq_end), "seq_start"],
        ["query file frames", (r) => "[" + r.query_file_start + ":" + r.query_file_end + "]", "query_file_start"],
        ["seq. file frames", (r) => "[" + r.seq_file_start + ":" + r.seq_file_end + "]", "seq_file_start"],
        ["time scale", (r) => r.time_scale.toFixed(3), "time_scale"],
        ["score", (r) => String(r.score), "score"],
        ["family", (r) => String(r.family), "family"],
        ["representative", (r) => r.representative ? "yes" : "", "representative"],
      ];
      let sortKey = null, descending = false, shown = PAGE_ROWS;
      const render = () => {
        const text = document.getElementById("row-filter").value.trim();
        const least = Number(document.getElementById("min-score").value) || 0;
        const only = document.getElementById("only-representatives").checked;
        let chosen = rows.filter((r) => (!text || r.seq.includes(text)) && r.score >= least && (!only || r.representative));
        if (sortKey) {
          chosen = chosen.slice().sort((x, y) => (x[sortKey] < y[sortKey] ? -1 : x[sortKey] > y[sortKey] ? 1 : 0) * (descending ? -1 : 1));
        }
        state.visible = chosen;
        fillTable(table, columns.map((c) => c[0]), chosen.slice(0, shown).map((r) => columns.map((c) => c[1](r))));
        [...table.tHead.rows[0].cells].forEach((cell, k) => {
          cell.classList.add("sortable");
          if (columns[k][2] === sortKey) cell.classList.add(descending ? "descending" : "ascending");
          cell.addEventListener("click", () => {
            descending = sortKey === columns[k][2] ? !descending : false;
            sortKey = columns[k][2];
            render();
          });
        });
        document.getElementById("row-count").textContent = chosen.length + " of " + rows.length + " connections, " +
          new Set(chosen.map((r) => r.seq)).size + " sequences" + (chosen.length > shown ? "; first " + shown + " shown" : "");
        document.getElementById("more-rows").hidden = chosen.length <= shown;
      };
      document.getElementById("more-rows").addEventListener("click", () => { shown += PAGE_ROWS; render(); });
      for (const id of ["row-filter", "min-score", "only-representatives"]) {
        document.getElementById(id).addEventListener("input", () => { shown = PAGE_ROWS; render(); });
      }
      render();
      document.body.dataset.ready = "1";
    }).catch(showError);
  }

  /* ---- pair page ---- */
  function showPair() {
    const a = Number(param("a")), b = Number(param("b"));
    const A = library.sequences[a], B = library.sequences[b];
    if (!A || !B || a >= b) { document.getElementById("heading").textContent = "No such pair"; return; }
    const key = a + "-" + b;
    document.title = A.id + " × " + B.id + " - WTSJ report";
    const heading = document.getElementById("heading");
    heading.replaceChildren(link(seqLink(a), A.id), document.createTextNode(" × "), link(seqLink(b), B.id));
    const loads = [loadTiles([tileKey(a, b)])];
    const isFeatured = key in library.featured;
    if (isFeatured) loads.push(loadScript("pairs/" + key + "/pair.js"));
    Promise.all(loads).then(() => {
      const rows = pairRows(a, b);
      const n = rows.length / 6;
      const families = new Map();
      for (let k = 0; k < rows.length; k += 6) {
        const f = rows[k + 4];
        const entry = families.get(f) || {family: f, members: 0};
        entry.members += 1;
        if (rows[k + 5] === 1) entry.connection = rows.slice(k, k + 4);
        families.set(f, entry);
      }
      document.getElementById("pair-facts").textContent = n + " maximal connections in " + families.size +
        " transition families; A: " + A.frames + " frames, B: " + B.frames + " frames at " + library.params.frame_rate + " fps";
      drawPairDiagram(rows, A, B);
      const detail = featured[key];
      const cuts = new Map(detail ? detail.families.map((f) => [f.family, f]) : []);
      const span = (s, e) => "[" + s + ":" + e + "] " + seconds(s) + "–" + seconds(e) + " s";
      fillTable(document.getElementById("families"),
        ["family", "connections", "representative in A", "in B", "score", "time scale", "best cut (A, B frames)", "splice"],
        [...families.values()].sort((x, y) => x.family - y.family).map((f) => {
          const [as, ae, bs, be] = f.connection;
          const swatch = el("span", {class: "swatch", style: "background:" + familyColor(f.family)}, String(f.family));
          const cut = cuts.get(f.family);
          const splice = detail && detail.splices.find((s) => s.family === f.family);
          const problem = detail && (detail.problems || []).find((p) => p.family === f.family);
          return [swatch, String(f.members), span(as, ae), span(bs, be), String(Math.min(ae - as, be - bs) + 1),
            ((be - bs + 1) / (ae - as + 1)).toFixed(3), cut ? cut.cut[0] + ", " + cut.cut[1] : "—",
            splice ? link("pairs/" + key + "/" + splice.file, splice.file) : problem ? "not made: " + problem.reason
              : "wtsj splice " + A.id + " " + B.id + " --family " + f.family];
        }));
      if (detail) {
        document.getElementById("full-view").hidden = false;
        document.getElementById("matrix-picture").src = "pairs/" + key + "/matrix.png";
        const box = document.getElementById("players");
        for (const problem of detail.problems || []) {
          box.append(el("p", {class: "error"}, "family " + problem.family + ": no splice: " + problem.reason));
        }
        detail.splices.forEach((splice, k) => {
          const frame = el("div", {class: "player", id: "player-" + k});
          box.append(frame);
          const downloads = [link("pairs/" + key + "/" + splice.file, "download " + splice.file)];
          if (splice.skeleton) downloads.push(link("pairs/" + key + "/" + splice.skeleton, "its skeleton " + splice.skeleton));
          WTSJ.players.push(new StickFigurePlayer(frame, splice, [A.id, B.id], downloads));
        });
      } else {
        document.getElementById("no-full-view").hidden = false;
        document.getElementById("full-view-command").textContent =
          "wtsj report --out " + library.results + " -o DIR --pair " + A.id + " " + B.id;
        document.getElementById("splice-command").textContent = "wtsj splice " + A.id + " " + B.id + " --out " + library.results;
      }
      document.body.dataset.ready = "1";
    }).catch(showError);
  }

  function drawPairDiagram(rows, A, B) {
    const canvas = document.getElementById("pair-diagram");
    const context = canvas.getContext("2d");
    const margin = 36, width = canvas.width - 2 * margin, height = canvas.height - 2 * margin;
    const x = (frame) => margin + (frame + 0.5) / B.frames * width;
    const y = (frame) => margin + height - (frame + 0.5) / A.frames * height;
    context.fillStyle = "#fff";
    context.fillRect(0, 0, canvas.width, canvas.height);
    context.strokeStyle = "#999";
    context.strokeRect(margin, margin, width, height);
    context.fillStyle = "#333";
    context.font = "12px sans-serif";
    context.fillText("B: " + B.id + " (" + (B.frames / library.params.frame_rate).toFixed(1) + " s)", margin, canvas.height - 10);
    context.save();
    context.translate(12, margin + height);
    context.rotate(-Math.PI / 2);
    context.fillText("A: " + A.id + " (" + (A.frames / library.params.frame_rate).toFixed(1) + " s)", 0, 0);
    context.restore();
    for (const representatives of [false, true]) {  // representatives on top
      for (let k = 0; k < rows.length; k += 6) {
        if ((rows[k + 5] === 1) !== representatives) continue;
        context.strokeStyle = familyColor(rows[k + 4]);
        context.lineWidth = representatives ? 3 : 1;
        context.beginPath();
        context.moveTo(x(rows[k + 2]), y(rows[k]));
        context.lineTo(x(rows[k + 3]), y(rows[k + 1]));
        context.stroke();
      }
    }
  }

  function showError(error) {
    const box = el("p", {class: "error"}, String(error.message || error));
    document.querySelector("main").prepend(box);
  }

  const state = {rows: [], visible: []};

  return {
    players: [],
    library(data) { library = data; },
    tile(key, pairs) { tiles[key] = pairs; },
    featured(data) { featured[data.key] = data; },
    /** The sequence page's rows (all, and those the filters keep), for tests and the console. */
    rows() { return state.rows.map(({partner, ...row}) => row); },
    visibleRows() { return state.visible.map(({partner, ...row}) => row); },
    mapCell(i, j) {  // the centre of the cell of sequences i (row), j (column), in CSS pixels from the canvas's outer corner
      const canvas = document.getElementById("library-map");
      const position = library.order.indexOf(i), other = library.order.indexOf(j);
      const scale = canvas.clientWidth / library.sequences.length;
      return {x: canvas.clientLeft + (other + 0.5) * scale, y: canvas.clientTop + (position + 0.5) * scale};
    },
    start(page) {
      setUpSearch();
      ({index: showIndex, sequence: showSequence, pair: showPair})[page]();
      if (page === "index") document.body.dataset.ready = "1";
    },
  };
})();

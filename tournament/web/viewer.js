/* RoboFlag match viewer: plays a match record back on a canvas. Every .rfv element holding a
   <script type="application/json" class="rfv-data"> becomes a viewer; window.viewers lists
   them, window.viewer is the first. No network: everything is in the page. */
(function () {
  "use strict";
  var COLOURS = { defender: "#1f6fd1", attacker: "#d62728", intercepted: "#8a8a8a",
                  infiltrated: "#e0a800" };
  var CELL = ["#ffffff", "#8c8c8c", "#f6c9c9", "#fbefc8"];
  var KEYS = "space play/pause, \u2190 \u2192 step, shift+\u2190 \u2192 10 steps, " +
             "home/end first/last, + \u2212 speed";

  function bytes(text) {
    var bin = atob(text), out = new Uint8Array(bin.length);
    for (var i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
    return out.buffer;
  }
  function el(tag, attrs, text) {
    var node = document.createElement(tag);
    if (attrs) for (var k in attrs) node.setAttribute(k, attrs[k]);
    if (text !== undefined) node.textContent = text;
    return node;
  }
  function ms(x) { return x >= 100 ? x.toFixed(0) : x >= 1 ? x.toFixed(2) : x.toFixed(3); }

  function Viewer(root, data) {
    this.root = root;
    this.data = data;
    var A = data.arena;
    this.width = A.width; this.height = A.height;
    this.cells = new Uint8Array(bytes(A.cells));
    var Ints = data.bits === 32 ? Uint32Array : Uint16Array;
    this.d = new Ints(bytes(data.defenders));
    this.a = new Ints(bytes(data.attackers));
    this.nd = data.nd; this.na = data.na; this.steps = data.steps;
    this.plan = { defender: new Float32Array(bytes(data.planning.defender)),
                  attacker: new Float32Array(bytes(data.planning.attacker)) };
    this.traj = null;
    if (data.trajectories) {
      var T = data.trajectories;
      this.traj = { sub: T.substeps, frames: T.frames,
                    defender: new Float32Array(bytes(T.defender)),
                    attacker: new Float32Array(bytes(T.attacker)) };
    }
    // When each attacker left play: [step, kind] (step Infinity while active).
    this.out = [];
    for (var i = 0; i < this.na; i++) this.out.push([Infinity, "active"]);
    for (var k = 0; k < data.events.length; k++) {
      var e = data.events[k];
      if (e[0] < this.out[e[2]][0]) this.out[e[2]] = [e[0], e[1] === "interception" ?
                                                       "intercepted" : "infiltrated"];
    }
    this.t = 0; this.frac = 0; this.playing = false; this.speed = 4; this.trail = -1;
    this.timer = null;
    this.build();
    this.drawStatic();
    this.step(0);
  }

  Viewer.prototype.build = function () {
    var self = this, d = this.data, m = d.match;
    var root = this.root;
    root.appendChild(el("h2", null, d.title));
    var sub = el("div", { "class": "rfv-sub" });
    var opts = d.options ? " (" + Object.keys(d.options).map(function (k) {
      var v = d.options[k]; return k + " " + (typeof v === "number" ? +v.toFixed(3) : v);
    }).join(", ") + ")" : "";
    sub.appendChild(document.createTextNode(
      "arena " + m.arena + " (" + this.width + " \u00d7 " + this.height + "), seed " + m.seed +
      ", " + (m.engine || "simple") + " engine" + opts + "; " + this.steps + " steps of at most " +
      m.max_steps + ", ended by " + m.end + ". "));
    if (m.status !== "normal") {
      sub.appendChild(el("span", { "class": "rfv-fault" },
        m.status + (m.at_fault ? " (" + m.at_fault + " at fault)" : "") +
        (m.message ? ": " + m.message : "")));
    }
    root.appendChild(sub);

    var main = el("div", { "class": "rfv-main" });
    var boardBox = el("div", { "class": "rfv-board" });
    var avail = Math.min(720, Math.max(240, (root.clientWidth || 900) - 340));
    this.cell = Math.max(3, Math.floor(Math.min(avail / this.width, 560 / this.height)));
    var W = this.cell * this.width, H = this.cell * this.height;
    var dpr = window.devicePixelRatio || 1;
    this.dpr = dpr;
    this.canvas = el("canvas", { "class": "rfv-canvas", width: W * dpr, height: H * dpr });
    this.canvas.style.width = W + "px"; this.canvas.style.height = H + "px";
    this.tip = el("div", { "class": "rfv-tip" });
    boardBox.appendChild(this.canvas); boardBox.appendChild(this.tip);
    main.appendChild(boardBox);

    var side = el("div", { "class": "rfv-side" });
    side.appendChild(el("h3", null, "Legend"));
    var legend = el("div", { "class": "rfv-legend" });
    [["rfv-dot", COLOURS.defender, "defender (D0, D1, \u2026)"],
     ["rfv-dot", COLOURS.attacker, "attacker (A0, \u2026)"],
     ["rfv-dot", COLOURS.intercepted, "intercepted \u00d7"],
     ["rfv-dot", COLOURS.infiltrated, "infiltrated \u2605"],
     ["", CELL[2], "defense zone"], ["", CELL[3], "low-energy zone"],
     ["", CELL[1], "obstacle"]].forEach(function (item) {
      var span = el("span"), sw = el("i", { "class": "rfv-sw " + item[0] });
      sw.style.background = item[1];
      span.appendChild(sw); span.appendChild(document.createTextNode(item[2]));
      legend.appendChild(span);
    });
    if (this.traj) {
      var span = el("span"); span.appendChild(document.createTextNode(
        "thin lines: continuous trajectories"));
      legend.appendChild(span);
    }
    side.appendChild(legend);
    side.appendChild(el("h3", null, "Units at this step"));
    this.unitTable = el("table", { "class": "rfv-units" });
    side.appendChild(this.unitTable);
    side.appendChild(el("h3", null, "Events"));
    this.eventList = el("div", { "class": "rfv-events" });
    d.events.forEach(function (e, i) {
      var r = Math.floor(e[3] / self.width), c = e[3] % self.width;
      var text = "step " + e[0] + ": A" + e[2] + " " + (e[1] === "interception" ?
        "intercepted" + (e[4] >= 0 ? " by D" + e[4] : "") + (e[5] ? " (swap)" : "") :
        "infiltrated") + " at [" + r + ", " + c + "]";
      var row = el("div", { "data-step": e[0] }, text);
      row.addEventListener("click", function () { self.pause(); self.step(e[0]); });
      self.eventList.appendChild(row);
    });
    if (m.status !== "normal") {
      var row = el("div", { "data-step": this.steps, "class": "rfv-fault" },
                   "step " + this.steps + ": " + m.status + (m.at_fault ? " by the " + m.at_fault
                   : ""));
      row.addEventListener("click", function () { self.pause(); self.step(self.steps); });
      this.eventList.appendChild(row);
    }
    if (!this.eventList.childNodes.length) this.eventList.appendChild(el("div", null, "none"));
    side.appendChild(this.eventList);
    if (d.messages) {
      side.appendChild(el("h3", null, "Network (Cornell engine)"));
      var net = el("table");
      ["defender", "attacker"].forEach(function (team) {
        var c = d.messages[team]; if (!c) return;
        var tr = el("tr");
        tr.appendChild(el("td", null, team));
        tr.appendChild(el("td", null, "state " + c.state_delivered + "/" + c.state_sent +
          " delivered, " + c.state_dropped + " lost; orders " + c.orders_delivered + "/" +
          c.orders_sent + ", " + c.orders_dropped + " lost, " + c.orders_over_bandwidth +
          " over bandwidth"));
        net.appendChild(tr);
      });
      side.appendChild(net);
    }
    side.appendChild(el("h3", null, "Strategies' figures for this step"));
    this.figTable = el("table", { "class": "rfv-figures" });
    side.appendChild(this.figTable);
    main.appendChild(side);
    root.appendChild(main);

    var controls = el("div", { "class": "rfv-controls" });
    function button(label, title, fn) {
      var b = el("button", { type: "button", title: title }, label);
      b.addEventListener("click", fn); controls.appendChild(b); return b;
    }
    button("|\u25c0", "first step (home)", function () { self.pause(); self.step(0); });
    button("\u25c0", "step back (\u2190)", function () { self.pause(); self.step(self.t - 1); });
    this.playButton = button("play", "play / pause (space)", function () { self.toggle(); });
    button("\u25b6", "step forward (\u2192)", function () { self.pause(); self.step(self.t + 1); });
    button("\u25b6|", "last step (end)", function () { self.pause(); self.step(self.steps); });
    this.scrub = el("input", { type: "range", min: 0, max: this.steps, value: 0,
                               "class": "rfv-scrub", "aria-label": "step" });
    this.scrub.addEventListener("input", function () { self.pause(); self.step(+self.scrub.value); });
    controls.appendChild(this.scrub);
    this.stepNo = el("span", { "class": "rfv-stepno" });
    controls.appendChild(this.stepNo);
    var speed = el("select", { title: "steps per second" });
    [1, 2, 4, 8, 16, 32].forEach(function (s) {
      var o = el("option", { value: s }, s + " steps/s"); if (s === 4) o.selected = true;
      speed.appendChild(o);
    });
    speed.addEventListener("change", function () { self.setSpeed(+speed.value); });
    this.speedSelect = speed;
    controls.appendChild(speed);
    var trail = el("select", { title: "trails" });
    [[-1, "full trails"], [10, "last 10 steps"], [3, "last 3 steps"], [0, "no trails"]]
      .forEach(function (t) { trail.appendChild(el("option", { value: t[0] }, t[1])); });
    trail.addEventListener("change", function () { self.trail = +trail.value; self.draw(); });
    controls.appendChild(trail);
    if (this.traj) {
      var lab = el("label"), box = el("input", { type: "checkbox" });
      box.checked = true; this.continuous = true;
      box.addEventListener("change", function () { self.continuous = box.checked; self.draw(); });
      lab.appendChild(box); lab.appendChild(document.createTextNode(" continuous positions"));
      controls.appendChild(lab);
    }
    root.appendChild(controls);

    var chartW = Math.max(W, 480);
    this.timeline = el("canvas", { "class": "rfv-timeline", width: chartW * dpr, height: 26 * dpr });
    this.timeline.style.width = chartW + "px"; this.timeline.style.height = "26px";
    this.chart = el("canvas", { "class": "rfv-chart", width: chartW * dpr, height: 90 * dpr });
    this.chart.style.width = chartW + "px"; this.chart.style.height = "90px";
    this.chartW = chartW;
    root.appendChild(this.timeline);
    root.appendChild(this.chart);
    this.chartNote = el("div", { "class": "rfv-keys" });
    root.appendChild(this.chartNote);
    root.appendChild(el("div", { "class": "rfv-keys" }, "keys: " + KEYS));
    [this.timeline, this.chart].forEach(function (cv) {
      cv.addEventListener("click", function (ev) {
        var box = cv.getBoundingClientRect();
        self.pause(); self.step(Math.round((ev.clientX - box.left) / box.width * self.steps));
      });
    });
    this.canvas.addEventListener("mousemove", function (ev) { self.hover(ev); });
    this.canvas.addEventListener("mouseleave", function () { self.tip.style.display = "none"; });
    root.addEventListener("pointerdown", function () { Viewer.active = self; });
    root.addEventListener("focusin", function () { Viewer.active = self; });
  };

  Viewer.prototype.drawStatic = function () {
    // The arena is drawn once, to an offscreen canvas the board copies each frame.
    var c = this.cell, dpr = this.dpr, W = this.width, H = this.height;
    var off = document.createElement("canvas");
    off.width = c * W * dpr; off.height = c * H * dpr;
    var g = off.getContext("2d");
    g.scale(dpr, dpr);
    g.fillStyle = CELL[0]; g.fillRect(0, 0, c * W, c * H);
    for (var s = 0; s < this.cells.length; s++) {
      var v = this.cells[s];
      if (v) { g.fillStyle = CELL[v]; g.fillRect((s % W) * c, Math.floor(s / W) * c, c, c); }
    }
    if (c >= 6) {
      g.strokeStyle = "rgba(0,0,0,0.08)"; g.lineWidth = 1; g.beginPath();
      for (var x = 0; x <= W; x++) { g.moveTo(x * c + 0.5, 0); g.lineTo(x * c + 0.5, H * c); }
      for (var y = 0; y <= H; y++) { g.moveTo(0, y * c + 0.5); g.lineTo(W * c, y * c + 0.5); }
      g.stroke();
    }
    // The DZ's outline: edges between a DZ cell and a cell outside it.
    g.strokeStyle = "#c62828"; g.lineWidth = Math.max(1, c / 8); g.beginPath();
    for (s = 0; s < this.cells.length; s++) {
      if (this.cells[s] !== 2) continue;
      var r = Math.floor(s / W), q = s % W;
      var out = function (rr, qq) { return rr < 0 || qq < 0 || rr >= H || qq >= W ||
                                            this.cells[rr * W + qq] !== 2; }.bind(this);
      if (out(r - 1, q)) { g.moveTo(q * c, r * c); g.lineTo(q * c + c, r * c); }
      if (out(r + 1, q)) { g.moveTo(q * c, r * c + c); g.lineTo(q * c + c, r * c + c); }
      if (out(r, q - 1)) { g.moveTo(q * c, r * c); g.lineTo(q * c, r * c + c); }
      if (out(r, q + 1)) { g.moveTo(q * c + c, r * c); g.lineTo(q * c + c, r * c + c); }
    }
    g.stroke();
    var z = this.data.arena.dz_centre;
    g.fillStyle = "#c62828";
    g.beginPath(); g.arc((z % W + 0.5) * c, (Math.floor(z / W) + 0.5) * c, Math.max(1, c / 8),
                         0, 2 * Math.PI); g.fill();
    this.static = off;
  };

  Viewer.prototype.sector = function (team, t, i) {
    return team === "defender" ? this.d[t * this.nd + i] : this.a[t * this.na + i];
  };
  Viewer.prototype.status = function (i, t) {
    return this.out[i][0] <= t ? this.out[i][1] : "active";
  };
  Viewer.prototype.xy = function (team, t, i, frac) {
    // Pixel centre of a unit at step t + frac (0 <= frac < 1, between steps while playing):
    // its continuous position where the record has one, else between sector centres.
    var c = this.cell, W = this.width;
    frac = t < this.steps ? frac || 0 : 0;
    if (this.traj && this.continuous) {
      var n = team === "defender" ? this.nd : this.na, f = (t + frac) * this.traj.sub;
      var f0 = Math.floor(f), f1 = Math.min(f0 + 1, this.traj.frames - 1), w = f - f0;
      var p = this.traj[team], k0 = (f0 * n + i) * 2, k1 = (f1 * n + i) * 2;
      return [(p[k0 + 1] * (1 - w) + p[k1 + 1] * w + 0.5) * c,
              (p[k0] * (1 - w) + p[k1] * w + 0.5) * c];
    }
    var s = this.sector(team, t, i), x = s % W + 0.5, y = Math.floor(s / W) + 0.5;
    if (frac > 0) {
      var q = this.sector(team, t + 1, i);
      x += (q % W + 0.5 - x) * frac; y += (Math.floor(q / W) + 0.5 - y) * frac;
    }
    return [x * c, y * c];
  };

  Viewer.prototype.draw = function () {
    var ctx = this.canvas.getContext("2d"), c = this.cell, t = this.t, self = this;
    ctx.setTransform(this.dpr, 0, 0, this.dpr, 0, 0);
    ctx.drawImage(this.static, 0, 0, c * this.width, c * this.height);
    var first = this.trail < 0 ? 0 : Math.max(0, t - this.trail);
    ctx.lineJoin = "round"; ctx.lineCap = "round";
    ["defender", "attacker"].forEach(function (team) {
      var n = team === "defender" ? self.nd : self.na, W = self.width;
      if (self.trail !== 0 && t > first) {
        ctx.strokeStyle = COLOURS[team]; ctx.globalAlpha = 0.55;
        ctx.lineWidth = Math.max(1.2, c / 6);
        ctx.beginPath();
        for (var i = 0; i < n; i++) {
          var end = team === "attacker" ? Math.min(t, self.out[i][0]) : t;
          for (var s = first; s <= end; s++) {
            var q = self.sector(team, s, i);
            var x = (q % W + 0.5) * c, y = (Math.floor(q / W) + 0.5) * c;
            if (s === first) ctx.moveTo(x, y); else ctx.lineTo(x, y);
          }
        }
        ctx.stroke();
      }
      if (self.traj && self.continuous && self.trail !== 0) {
        var p = self.traj[team], sub = self.traj.sub, f0 = first * sub, f1 = t * sub;
        ctx.globalAlpha = 0.9; ctx.lineWidth = 1; ctx.beginPath();
        for (i = 0; i < n; i++) {
          for (var f = f0; f <= f1; f++) {
            var k = (f * n + i) * 2, px = (p[k + 1] + 0.5) * c, py = (p[k] + 0.5) * c;
            if (f === f0) ctx.moveTo(px, py); else ctx.lineTo(px, py);
          }
        }
        ctx.stroke();
      }
      ctx.globalAlpha = 1;
    });
    // Events so far: black crosses (interceptions), gold stars (infiltrations).
    this.data.events.forEach(function (e) {
      if (e[0] > t) return;
      var x = (e[3] % self.width + 0.5) * c, y = (Math.floor(e[3] / self.width) + 0.5) * c;
      var r = Math.max(3, c * 0.42), fresh = e[0] === t;
      if (e[1] === "interception") {
        ctx.strokeStyle = "#111"; ctx.lineWidth = Math.max(1.5, c / 7);
        ctx.beginPath(); ctx.moveTo(x - r, y - r); ctx.lineTo(x + r, y + r);
        ctx.moveTo(x + r, y - r); ctx.lineTo(x - r, y + r); ctx.stroke();
      } else {
        star(ctx, x, y, r * 1.2, COLOURS.infiltrated);
      }
      if (fresh) {
        ctx.strokeStyle = "#ff9800"; ctx.lineWidth = 2;
        ctx.beginPath(); ctx.arc(x, y, r * 1.9, 0, 2 * Math.PI); ctx.stroke();
      }
    });
    var radius = Math.max(2.5, c * 0.36), label = c >= 14;
    ctx.textAlign = "center"; ctx.textBaseline = "middle";
    ctx.font = "bold " + Math.max(8, Math.floor(c * 0.42)) + "px system-ui, sans-serif";
    function unit(team, i, colour, text) {
      var p = self.xy(team, t, i, self.frac);
      ctx.fillStyle = colour; ctx.beginPath(); ctx.arc(p[0], p[1], radius, 0, 2 * Math.PI);
      ctx.fill();
      ctx.strokeStyle = "#fff"; ctx.lineWidth = 1; ctx.stroke();
      if (label) { ctx.fillStyle = "#fff"; ctx.fillText(text, p[0], p[1] + 0.5); }
    }
    for (var i = 0; i < this.na; i++) {
      var st = this.status(i, t);
      unit("attacker", i, st === "active" ? COLOURS.attacker : COLOURS[st], "A" + i);
    }
    for (i = 0; i < this.nd; i++) unit("defender", i, COLOURS.defender, "D" + i);
    if (t === this.steps && this.data.match.status !== "normal") {
      ctx.fillStyle = "rgba(176,0,32,0.85)"; ctx.fillRect(0, 0, c * this.width, 22);
      ctx.fillStyle = "#fff"; ctx.font = "bold 12px system-ui, sans-serif";
      ctx.textAlign = "left";
      ctx.fillText(this.data.match.status + (this.data.match.at_fault ? " (" +
                   this.data.match.at_fault + " at fault)" : ""), 6, 11);
    }
  };

  function star(ctx, x, y, r, colour) {
    ctx.beginPath();
    for (var k = 0; k < 10; k++) {
      var a = -Math.PI / 2 + k * Math.PI / 5, rr = k % 2 ? r * 0.45 : r;
      var px = x + rr * Math.cos(a), py = y + rr * Math.sin(a);
      if (k) ctx.lineTo(px, py); else ctx.moveTo(px, py);
    }
    ctx.closePath(); ctx.fillStyle = colour; ctx.fill();
    ctx.strokeStyle = "#333"; ctx.lineWidth = 1; ctx.stroke();
  }

  Viewer.prototype.drawTimeline = function () {
    var g = this.timeline.getContext("2d"), W = this.chartW, n = Math.max(this.steps, 1);
    g.setTransform(this.dpr, 0, 0, this.dpr, 0, 0);
    g.clearRect(0, 0, W, 26);
    g.fillStyle = "#eef1f5"; g.fillRect(0, 8, W, 10);
    g.fillStyle = "#9fb7d6"; g.fillRect(0, 8, W * this.t / n, 10);
    var x = function (s) { return 4 + (W - 8) * s / n; };
    this.data.events.forEach(function (e) {
      if (e[1] === "interception") {
        g.strokeStyle = "#111"; g.lineWidth = 2; g.beginPath();
        g.moveTo(x(e[0]) - 4, 9); g.lineTo(x(e[0]) + 4, 17);
        g.moveTo(x(e[0]) + 4, 9); g.lineTo(x(e[0]) - 4, 17); g.stroke();
      } else {
        star(g, x(e[0]), 13, 6, COLOURS.infiltrated);
      }
    });
    if (this.data.match.status !== "normal") {
      g.fillStyle = "#b00020"; g.fillRect(x(this.steps) - 3, 2, 6, 22);
    }
    g.fillStyle = "#222"; g.fillRect(x(this.t) - 1, 0, 2, 26);
  };

  Viewer.prototype.drawChart = function () {
    // Planning time per step, both teams, on a log scale.
    var g = this.chart.getContext("2d"), W = this.chartW, H = 90, n = Math.max(this.steps, 1);
    g.setTransform(this.dpr, 0, 0, this.dpr, 0, 0);
    g.clearRect(0, 0, W, H);
    var lo = Infinity, hi = 0, plan = this.plan;
    ["defender", "attacker"].forEach(function (team) {
      for (var i = 0; i < plan[team].length; i++) {
        var v = plan[team][i];
        if (v > 0) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
      }
    });
    g.fillStyle = "#666"; g.font = "11px system-ui, sans-serif"; g.textAlign = "left";
    g.textBaseline = "top";
    if (!(hi > 0)) { g.fillText("no planning times in the record", 6, 6); return; }
    lo = Math.min(lo, hi / 10);
    var L = Math.log(lo), R = Math.log(hi) - L || 1;
    var x = function (s) { return 4 + (W - 8) * (s + 0.5) / n; };
    var y = function (v) { return H - 12 - (H - 24) * (Math.log(Math.max(v, lo)) - L) / R; };
    g.strokeStyle = "#ddd"; g.lineWidth = 1; g.beginPath();
    g.moveTo(0, y(hi) + 0.5); g.lineTo(W, y(hi) + 0.5);
    g.moveTo(0, y(lo) + 0.5); g.lineTo(W, y(lo) + 0.5); g.stroke();
    g.fillText("planning time per step, log scale: max " + ms(hi * 1e3) + " ms", 6, 0);
    g.textBaseline = "bottom"; g.fillText(ms(lo * 1e3) + " ms", 6, H);
    ["defender", "attacker"].forEach(function (team) {
      var p = plan[team]; if (!p.length) return;
      g.strokeStyle = COLOURS[team]; g.lineWidth = 1.5; g.beginPath();
      for (var i = 0; i < p.length; i++) {
        if (i) g.lineTo(x(i), y(p[i])); else g.moveTo(x(i), y(p[i]));
      }
      g.stroke();
    });
    g.fillStyle = "rgba(0,0,0,0.7)"; g.fillRect(x(Math.min(this.t, n - 1)) - 0.5, 12, 1.5, H - 24);
  };

  Viewer.prototype.drawSide = function () {
    var t = this.t, self = this, W = this.width;
    var rows = document.createDocumentFragment();
    var head = el("tr");
    ["unit", "sector", "[row, col]", "state"].forEach(function (h) {
      head.appendChild(el("th", null, h)); });
    rows.appendChild(head);
    function add(id, team, i, state) {
      var s = self.sector(team, t, i), tr = el("tr");
      tr.appendChild(el("td", null, id)); tr.appendChild(el("td", null, String(s)));
      tr.appendChild(el("td", null, "[" + Math.floor(s / W) + ", " + (s % W) + "]"));
      var td = el("td", null, state); td.style.color = state === "active" ? "" :
        COLOURS[state] || ""; tr.appendChild(td);
      rows.appendChild(tr);
    }
    for (var i = 0; i < this.nd; i++) add("D" + i, "defender", i, "");
    for (i = 0; i < this.na; i++) add("A" + i, "attacker", i, this.status(i, t));
    this.unitTable.replaceChildren(rows);
    // The figures a strategy reported when it planned from this step.
    var figs = document.createDocumentFragment(), any = false;
    ["defender", "attacker"].forEach(function (team) {
      var F = self.data.figures[team];
      if (!F || !F.keys.length) return;
      for (var k = 0; k < F.keys.length; k++) {
        var v = t < F.values[k].length ? F.values[k][t] : "";
        if (v === "") continue;
        var tr = el("tr");
        tr.appendChild(el("td", null, team));
        tr.appendChild(el("td", null, F.labels[k]));
        tr.appendChild(el("td", null, v));
        figs.appendChild(tr); any = true;
      }
    });
    if (!any) {
      var tr = el("tr");
      tr.appendChild(el("td", null, t === this.steps ? "none: the match is over" :
                        "none reported for this step"));
      figs.appendChild(tr);
    }
    this.figTable.replaceChildren(figs);
    var nodes = this.eventList.childNodes;
    for (i = 0; i < nodes.length; i++) {
      nodes[i].classList.toggle("rfv-now", +nodes[i].getAttribute("data-step") === t);
    }
    var note = [];
    ["defender", "attacker"].forEach(function (team) {
      var p = self.plan[team];
      if (t < p.length) note.push(team + " planned step " + t + " in " + ms(p[t] * 1e3) + " ms");
    });
    this.chartNote.textContent = note.join("; ");
  };

  Viewer.prototype.step = function (n) {
    var t = Math.max(0, Math.min(this.steps, Math.round(+n || 0)));
    this.t = t; this.frac = 0;
    this.scrub.value = t;
    this.stepNo.textContent = "step " + t + " / " + this.steps;
    this.root.setAttribute("data-step", t);
    if (window.viewers && window.viewers.length === 1 && window.viewers[0] === this) {
      clearTimeout(this.linkTimer);  // the address follows once stepping stops (the browser
      this.linkTimer = setTimeout(function () {  // refuses many address changes a second)
        history.replaceState(null, "", "#step=" + t); }, 300);
    }
    this.draw(); this.drawTimeline(); this.drawChart(); this.drawSide();
    return t;
  };
  Viewer.prototype.current = function () { return this.t; };
  Viewer.prototype.positions = function (n) {
    // Each unit's sector, [row, col] and state at step n (default: the step shown).
    var t = n === undefined ? this.t : Math.max(0, Math.min(this.steps, n)), self = this;
    function at(team, count) {
      var out = [];
      for (var i = 0; i < count; i++) {
        var s = self.sector(team, t, i);
        out.push({ id: (team === "defender" ? "D" : "A") + i, sector: s,
                   row: Math.floor(s / self.width), col: s % self.width,
                   state: team === "attacker" ? self.status(i, t) : "active" });
      }
      return out;
    }
    return { step: t, defenders: at("defender", this.nd), attackers: at("attacker", this.na) };
  };
  Viewer.prototype.play = function () {
    // Units glide between steps, one animation frame at a time; the tables, timeline and
    // chart change when a step is reached.
    if (this.playing) return;
    if (this.t >= this.steps) this.step(0);
    this.playing = true; this.playButton.textContent = "pause";
    var self = this, phase = this.t, last = null;
    function tick(now) {
      if (!self.playing) return;
      phase += last === null ? 0 : (now - last) / 1000 * self.speed;
      last = now;
      if (phase >= self.steps) { self.pause(); self.step(self.steps); return; }
      var n = Math.floor(phase);
      if (n !== self.t) self.step(n);
      self.frac = phase - n; self.draw();
      self.timer = requestAnimationFrame(tick);
    }
    this.timer = requestAnimationFrame(tick);
  };
  Viewer.prototype.pause = function () {
    if (this.timer) cancelAnimationFrame(this.timer);
    this.timer = null; this.playing = false; this.playButton.textContent = "play";
    if (this.frac) { this.frac = 0; this.draw(); }
  };
  Viewer.prototype.toggle = function () { if (this.playing) this.pause(); else this.play(); };
  Viewer.prototype.setSpeed = function (s) { this.speed = s; this.speedSelect.value = s; };
  Viewer.prototype.hover = function (ev) {
    var box = this.canvas.getBoundingClientRect(), c = this.cell;
    var col = Math.floor((ev.clientX - box.left) / c), row = Math.floor((ev.clientY - box.top) / c);
    if (col < 0 || row < 0 || col >= this.width || row >= this.height) return;
    var s = row * this.width + col, here = [], i;
    for (i = 0; i < this.nd; i++) if (this.sector("defender", this.t, i) === s) here.push("D" + i);
    for (i = 0; i < this.na; i++) {
      if (this.sector("attacker", this.t, i) === s) {
        var st = this.status(i, this.t);
        here.push("A" + i + (st === "active" ? "" : " " + st));
      }
    }
    var zone = ["", "obstacle", "defense zone", "low-energy zone"][this.cells[s]];
    this.tip.textContent = "sector " + s + " [" + row + ", " + col + "]" + (zone ? ", " + zone : "")
      + (here.length ? ": " + here.join(", ") : "");
    this.tip.style.left = (col + 1) * c + 4 + "px"; this.tip.style.top = row * c + "px";
    this.tip.style.display = "block";
  };

  var SPEEDS = [1, 2, 4, 8, 16, 32];
  function onKey(ev) {
    var v = Viewer.active || window.viewer;
    if (!v) return;
    // A page of several viewers (a report) keeps its keys for scrolling until one is chosen.
    if (window.viewers.length > 1 && !v.root.contains(document.activeElement)) return;
    var tag = ev.target && ev.target.tagName;
    if (tag === "INPUT" && ev.target.type !== "checkbox" || tag === "SELECT" ||
        tag === "TEXTAREA") return;
    var big = ev.shiftKey ? 10 : 1, i = SPEEDS.indexOf(v.speed);
    switch (ev.key) {
      case " ": v.toggle(); break;
      case "ArrowRight": v.pause(); v.step(v.t + big); break;
      case "ArrowLeft": v.pause(); v.step(v.t - big); break;
      case "Home": v.pause(); v.step(0); break;
      case "End": v.pause(); v.step(v.steps); break;
      case "+": case "=": v.setSpeed(SPEEDS[Math.min(SPEEDS.length - 1, i + 1)]); break;
      case "-": v.setSpeed(SPEEDS[Math.max(0, i - 1)]); break;
      default: return;
    }
    ev.preventDefault();
  }

  function start() {
    window.viewers = window.viewers || [];
    var roots = document.querySelectorAll(".rfv");
    for (var i = 0; i < roots.length; i++) {
      var root = roots[i];
      if (root.rfv) continue;
      var script = root.querySelector("script.rfv-data");
      if (!script) continue;
      root.rfv = new Viewer(root, JSON.parse(script.textContent));
      window.viewers.push(root.rfv);
    }
    window.viewer = window.viewers[0];
    Viewer.active = Viewer.active || window.viewer;
    var linked = /step=(\d+)/.exec(location.hash);  // a page of one match: #step=N links a step
    if (linked && window.viewers.length === 1) window.viewer.step(+linked[1]);
    window.viewerReadyMs = performance.now();  // for load-time measurements
  }
  window.RoboFlagViewer = { start: start, Viewer: Viewer };
  document.addEventListener("keydown", onKey);
  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", start);
  else start();
})();

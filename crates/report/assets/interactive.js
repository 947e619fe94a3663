// drivecycle report: hover read-outs, series toggles and zoom on time series for the charts
// inlined in report.html. Written for drivecycle; MIT OR Apache-2.0, like the rest of the project.
// No network, no dependencies. The charts are plain SVG and read the same with scripts off: this
// only adds to them, reading values back from each line's data-map (x_lo x_hi px_0 px_1 y_lo
// y_hi py_0 py_1: data to SVG pixels) and points.
// A link ending in #hover=STEM@X shows the read-out of chart STEM at x = X on load, and
// #zoom=STEM@A-B zooms it to A..B (how the report's browser test drives it).
(function () {
  "use strict";
  // The SVG namespace, read from the charts themselves, so no URL is written here.
  var NS = null;

  function unit(label) {
    var m = /\(([^)]*)\)\s*$/.exec(label || "");
    return m ? m[1] : "";
  }
  function num(v) {
    var a = Math.abs(v);
    var d = a >= 1000 ? 0 : a >= 100 ? 1 : a >= 10 ? 2 : 3;
    return v.toFixed(d);
  }

  // One drawn series element: its map, its points in pixels and in data units.
  function Line(el) {
    var m = (el.getAttribute("data-map") || "").split(" ").map(Number);
    this.el = el;
    this.name = el.getAttribute("data-series") || "";
    this.xLabel = el.getAttribute("data-x") || "";
    this.yLabel = el.getAttribute("data-y") || "";
    this.m = m;
    this.full = [m[0], m[1]];
    this.left = Math.min(m[2], m[3]);
    this.right = Math.max(m[2], m[3]);
    this.top = Math.min(m[6], m[7]);
    this.bottom = Math.max(m[6], m[7]);
    this.data = [];
    var pts = el.tagName === "polyline" ? (el.getAttribute("points") || "").trim().split(/\s+/) : [];
    for (var i = 0; i < pts.length; i++) {
      var xy = pts[i].split(",");
      this.data.push([this.toX(+xy[0]), this.toY(+xy[1])]);
    }
    this.sorted = this.data.every(function (p, i, a) { return i === 0 || a[i - 1][0] <= p[0]; });
  }
  Line.prototype.toX = function (px) { var m = this.m; return m[0] + (px - m[2]) / (m[3] - m[2]) * (m[1] - m[0]); };
  Line.prototype.toY = function (py) { var m = this.m; return m[4] + (py - m[6]) / (m[7] - m[6]) * (m[5] - m[4]); };
  Line.prototype.visible = function () { return this.el.style.display !== "none"; };
  // The value at data x: linear between the neighbouring points.
  Line.prototype.at = function (x) {
    var d = this.data, lo = 0, hi = d.length - 1;
    if (!this.sorted || hi < 0 || x < d[0][0] || x > d[hi][0]) return null;
    while (hi - lo > 1) { var mid = (lo + hi) >> 1; if (d[mid][0] <= x) lo = mid; else hi = mid; }
    var a = d[lo], b = d[hi];
    return b[0] === a[0] ? a[1] : a[1] + (x - a[0]) / (b[0] - a[0]) * (b[1] - a[1]);
  };

  function Chart(svg) {
    var self = this;
    this.svg = svg;
    this.lines = [];
    var els = svg.querySelectorAll(".dc-line, .dc-dots, .dc-cells");
    for (var i = 0; i < els.length; i++) this.lines.push(new Line(els[i]));
    this.time = this.lines.some(function (l) { return /^time/.test(l.xLabel) && l.sorted; });
    this.readout = document.createElement("div");
    this.readout.className = "dc-readout";
    this.readout.hidden = true;
    svg.parentNode.insertBefore(this.readout, svg.nextSibling);
    this.guide = document.createElementNS(NS, "line");
    this.guide.setAttribute("stroke", "#222");
    this.guide.setAttribute("stroke-width", "1");
    this.guide.setAttribute("stroke-dasharray", "2 3");
    this.guide.style.display = "none";
    svg.appendChild(this.guide);
    this.toolbar();
    svg.addEventListener("mousemove", function (e) { self.hover(self.point(e)); });
    svg.addEventListener("mouseleave", function () { self.readout.hidden = true; self.guide.style.display = "none"; });
    if (this.time) this.zoomable();
  }

  Chart.prototype.point = function (e) {
    var p = this.svg.createSVGPoint();
    p.x = e.clientX; p.y = e.clientY;
    var ctm = this.svg.getScreenCTM();
    return ctm ? p.matrixTransform(ctm.inverse()) : p;
  };

  // Buttons that show and hide each series, and undo a zoom.
  Chart.prototype.toolbar = function () {
    var self = this, names = [];
    this.lines.forEach(function (l) { if (names.indexOf(l.name) < 0) names.push(l.name); });
    var bar = document.createElement("div");
    bar.className = "dc-toolbar";
    if (names.length > 1) {
      names.forEach(function (n) {
        var b = document.createElement("button");
        b.type = "button";
        b.textContent = n;
        b.setAttribute("aria-pressed", "true");
        b.addEventListener("click", function () {
          var on = b.getAttribute("aria-pressed") !== "true";
          b.setAttribute("aria-pressed", on ? "true" : "false");
          self.lines.forEach(function (l) { if (l.name === n) l.el.style.display = on ? "" : "none"; });
        });
        bar.appendChild(b);
      });
    }
    if (this.time) {
      var r = document.createElement("button");
      r.type = "button";
      r.className = "dc-reset";
      r.textContent = "reset zoom";
      r.hidden = true;
      r.addEventListener("click", function () { self.zoom(null); });
      bar.appendChild(r);
      this.reset = r;
      var hint = document.createElement("span");
      hint.className = "dc-hint";
      hint.textContent = "drag across the chart to zoom";
      bar.appendChild(hint);
    }
    if (bar.childNodes.length) this.svg.parentNode.insertBefore(bar, this.svg);
  };

  Chart.prototype.hover = function (p) {
    var rows = [], xText = null, guideX = null, lines = this.lines;
    for (var i = 0; i < lines.length; i++) {
      var l = lines[i];
      if (!l.visible() || p.x < l.left || p.x > l.right || p.y < l.top - 4 || p.y > l.bottom + 4) continue;
      if (l.el.classList.contains("dc-cells")) {
        rows.push(this.cellAt(l, p));
        continue;
      }
      if (l.el.tagName !== "polyline") {
        rows.push(this.nearestDot(l, p));
        continue;
      }
      var x = l.toX(p.x), y = l.at(x);
      if (y === null) continue;
      if (xText === null) { xText = l.xLabel.replace(/\s*\([^)]*\)\s*$/, "") + " " + num(x) + " " + unit(l.xLabel); guideX = p.x; this.guideRange = [l.top, l.bottom]; }
      rows.push(l.name + ": " + num(y) + " " + unit(l.yLabel));
    }
    rows = rows.filter(Boolean);
    if (!rows.length) { this.readout.hidden = true; this.guide.style.display = "none"; return; }
    this.readout.textContent = (xText ? xText + " · " : "") + rows.join(" · ");
    this.readout.hidden = false;
    if (guideX !== null) {
      var g = this.guide;
      g.setAttribute("x1", guideX); g.setAttribute("x2", guideX);
      g.setAttribute("y1", this.guideRange[0]); g.setAttribute("y2", this.guideRange[1]);
      g.style.display = "";
    }
  };

  // The dot of a scatter nearest the pointer, within 12 px.
  Chart.prototype.nearestDot = function (l, p) {
    var best = null, bd = 144, dots = l.el.querySelectorAll("circle");
    for (var i = 0; i < dots.length; i++) {
      var dx = +dots[i].getAttribute("cx") - p.x, dy = +dots[i].getAttribute("cy") - p.y, d = dx * dx + dy * dy;
      if (d < bd) { bd = d; best = dots[i]; }
    }
    if (!best) return null;
    var cx = +best.getAttribute("cx"), cy = +best.getAttribute("cy");
    return l.name + ": " + num(l.toX(cx)) + " " + unit(l.xLabel) + ", " + num(l.toY(cy)) + " " + unit(l.yLabel);
  };

  // A heat map's cell under the pointer: its panel, bins and value (the cell's <title>).
  Chart.prototype.cellAt = function (l, p) {
    var cells = l.el.querySelectorAll("rect");
    for (var i = 0; i < cells.length; i++) {
      var c = cells[i], x = +c.getAttribute("x"), y = +c.getAttribute("y");
      if (p.x >= x && p.x < x + +c.getAttribute("width") && p.y >= y && p.y < y + +c.getAttribute("height")) {
        var t = c.querySelector("title");
        return l.name + ": " + (t ? t.textContent : num(+c.getAttribute("data-v")));
      }
    }
    return null;
  };

  // Drag to zoom the x axis; the lines are redrawn from their data, the axis gets new ticks.
  Chart.prototype.zoomable = function () {
    var self = this, start = null;
    this.svg.addEventListener("mousedown", function (e) { start = self.point(e); e.preventDefault(); });
    this.svg.addEventListener("mouseup", function (e) {
      if (!start) return;
      var end = self.point(e), l = self.lines[0];
      if (Math.abs(end.x - start.x) > 6 && l) self.zoom([l.toX(Math.min(start.x, end.x)), l.toX(Math.max(start.x, end.x))]);
      start = null;
    });
    this.svg.addEventListener("dblclick", function () { self.zoom(null); });
  };

  Chart.prototype.zoom = function (range) {
    var svg = this.svg, first = this.lines[0];
    if (!first) return;
    var hideable = svg.querySelectorAll("polygon, line, text");
    for (var i = 0; i < hideable.length; i++) {
      var e = hideable[i];
      if (e === this.guide) continue;
      var vertical = e.tagName === "line" && e.getAttribute("x1") === e.getAttribute("x2") &&
        +e.getAttribute("x1") > first.left && +e.getAttribute("x1") < first.right;
      var ty = +e.getAttribute("y");
      var tick = e.tagName === "text" && /^\s*-?[\d.]+\s*$/.test(e.textContent) && e.getAttribute("text-anchor") === "middle" &&
        this.lines.some(function (l) { return ty > l.bottom && ty < l.bottom + 30; });
      if (e.tagName === "polygon" || vertical || tick) e.style.display = range ? "none" : "";
    }
    var old = svg.querySelectorAll(".dc-zoom-tick");
    for (i = 0; i < old.length; i++) old[i].parentNode.removeChild(old[i]);
    var bottoms = [];
    this.lines.forEach(function (l) {
      if (l.el.tagName !== "polyline") return;
      var lo = range ? range[0] : l.full[0], hi = range ? range[1] : l.full[1];
      var keep = l.data.filter(function (p, k, a) {
        return (p[0] >= lo && p[0] <= hi) || (a[k + 1] && a[k + 1][0] >= lo && p[0] < lo) || (a[k - 1] && a[k - 1][0] <= hi && p[0] > hi);
      });
      l.el.setAttribute("points", keep.map(function (p) {
        var px = l.m[2] + (Math.min(Math.max(p[0], lo), hi) - lo) / (hi - lo) * (l.m[3] - l.m[2]);
        var py = l.m[6] + (p[1] - l.m[4]) / (l.m[5] - l.m[4]) * (l.m[7] - l.m[6]);
        return px.toFixed(2) + "," + py.toFixed(2);
      }).join(" "));
      l.m = [lo, hi, l.m[2], l.m[3], l.m[4], l.m[5], l.m[6], l.m[7]];
      l.el.setAttribute("data-map", l.m.join(" "));
      if (bottoms.indexOf(l.bottom) < 0) bottoms.push(l.bottom);
    });
    if (range) {
      bottoms.forEach(function (b) {
        for (var k = 0; k <= 5; k++) {
          var x = range[0] + (range[1] - range[0]) * k / 5;
          var t = document.createElementNS(NS, "text");
          t.setAttribute("class", "dc-zoom-tick");
          t.setAttribute("x", first.m[2] + (first.m[3] - first.m[2]) * k / 5);
          t.setAttribute("y", b + 18);
          t.setAttribute("text-anchor", "middle");
          t.setAttribute("font-size", "11.3");
          t.setAttribute("fill", "#666");
          t.textContent = num(x);
          svg.appendChild(t);
        }
      });
    }
    if (this.reset) this.reset.hidden = !range;
    svg.setAttribute("data-zoom", range ? num(range[0]) + " " + num(range[1]) : "");
  };

  function byStem(stem) {
    var svg = document.getElementById("chart-" + stem);
    return svg && svg.dcChart;
  }

  function init() {
    var svgs = document.querySelectorAll("figure svg");
    if (svgs.length) NS = svgs[0].namespaceURI;
    for (var i = 0; i < svgs.length; i++) {
      if (svgs[i].querySelector(".dc-line, .dc-dots, .dc-cells")) svgs[i].dcChart = new Chart(svgs[i]);
    }
    var m = /^#(hover|zoom)=([\w-]+)@(-?[\d.]+)(?:-(-?[\d.]+))?$/.exec(location.hash);
    var c = m && byStem(m[2]);
    if (!c) return;
    c.svg.parentNode.scrollIntoView();
    if (m[1] === "zoom" && m[4]) { c.zoom([+m[3], +m[4]]); return; }
    var l = c.lines[0];
    var px = l.m[2] + (+m[3] - l.m[0]) / (l.m[1] - l.m[0]) * (l.m[3] - l.m[2]);
    var pt = c.svg.createSVGPoint();
    pt.x = px; pt.y = (l.top + l.bottom) / 2;
    var s = pt.matrixTransform(c.svg.getScreenCTM());
    c.svg.dispatchEvent(new MouseEvent("mousemove", { clientX: s.x, clientY: s.y, bubbles: true }));
  }

  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", init);
  else init();
})();

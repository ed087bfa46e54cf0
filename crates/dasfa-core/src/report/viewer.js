// dasfa report: the 3D view of the structure and its mode shapes (a small
// canvas-2D wireframe viewer: orthographic projection, drag to rotate,
// shift+drag to pan, wheel to zoom; no WebGL, no network).
(function () {
  "use strict";
  var data = JSON.parse(document.getElementById("dasfa-data").textContent);
  var scene = data.scene;
  var canvas = document.getElementById("canvas3d");
  var ctx = canvas.getContext("2d");
  var colors = ["#555555", "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2"];
  var select = document.getElementById("mode-select");
  var amp = document.getElementById("amplitude");
  var animate = document.getElementById("animate");
  var modes = scene.modes;
  // the structure's size and centre (for the view and the amplitude scale)
  var lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  scene.components.forEach(function (c) {
    c.positions.forEach(function (p) {
      for (var k = 0; k < 3; k++) { lo[k] = Math.min(lo[k], p[k]); hi[k] = Math.max(hi[k], p[k]); }
    });
  });
  var centre = [0, 1, 2].map(function (k) { return 0.5 * (lo[k] + hi[k]); });
  var size = Math.max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2], 1e-3);
  var view = {};
  function resetView() { view.yaw = -0.6; view.pitch = 0.45; view.zoom = 1.0; view.pan = [0, 0]; }
  resetView();
  // the largest node displacement of each mode (to scale the amplitude)
  var modeMax = modes.displacements.map(function (m) {
    var mx = 0;
    m.forEach(function (c) { c.forEach(function (d) { mx = Math.max(mx, Math.hypot(d[0], d[1], d[2])); }); });
    return mx;
  });
  modes.frequencies_hz.forEach(function (f, k) {
    var o = document.createElement("option");
    o.value = String(k);
    o.textContent = "mode " + (k + 1) + ": " + f.toFixed(4) + " Hz" + (k < modes.n_rigid ? " (rigid)" : "");
    select.appendChild(o);
  });
  var legend = document.getElementById("legend3d");
  scene.components.forEach(function (c, i) {
    var s = document.createElement("span");
    s.innerHTML = "<i style=\"background:" + colors[i % colors.length] + "\"></i>";
    s.appendChild(document.createTextNode(c.name + " (" + c.positions.length + " nodes, " + c.edges.length + " edges)"));
    legend.appendChild(s);
  });
  function project(p) {
    // B axes: rotate about z (yaw) then tilt (pitch); screen x right, y up = z
    var x = p[0] - centre[0], y = p[1] - centre[1], z = p[2] - centre[2];
    var cy = Math.cos(view.yaw), sy = Math.sin(view.yaw), cp = Math.cos(view.pitch), sp = Math.sin(view.pitch);
    var x1 = cy * x - sy * y, y1 = sy * x + cy * y;
    var sx = x1, sz = cp * z - sp * y1;
    var s = view.zoom * 0.8 * Math.min(canvas.width, canvas.height) / size;
    return [canvas.width / 2 + view.pan[0] + s * sx, canvas.height / 2 + view.pan[1] - s * sz];
  }
  function drawShape(offsets, ghost) {
    scene.components.forEach(function (c, i) {
      var pts = c.positions.map(function (p, j) {
        var d = offsets ? offsets[i][j] : [0, 0, 0];
        return project([p[0] + d[0], p[1] + d[1], p[2] + d[2]]);
      });
      ctx.strokeStyle = ghost ? "rgba(150,150,150,0.45)" : colors[i % colors.length];
      ctx.fillStyle = ctx.strokeStyle;
      ctx.lineWidth = ghost ? 1 : 2;
      ctx.beginPath();
      c.edges.forEach(function (e) {
        ctx.moveTo(pts[e[0]][0], pts[e[0]][1]);
        ctx.lineTo(pts[e[1]][0], pts[e[1]][1]);
      });
      ctx.stroke();
      pts.forEach(function (q) { ctx.fillRect(q[0] - 2, q[1] - 2, 4, 4); });
    });
  }
  function drawAxes() {
    var o = project(centre), L = 0.15 * size;
    ["x", "y", "z"].forEach(function (name, k) {
      var p = centre.slice(); p[k] += L;
      var q = project(p);
      ctx.strokeStyle = ["#d62728", "#2ca02c", "#1f77b4"][k];
      ctx.lineWidth = 1.5;
      ctx.beginPath(); ctx.moveTo(o[0], o[1]); ctx.lineTo(q[0], q[1]); ctx.stroke();
      ctx.fillStyle = ctx.strokeStyle;
      ctx.fillText(name + "_B", q[0] + 3, q[1] - 3);
    });
  }
  // draw at animation phase `phase` (rad) of the selected mode
  function drawAt(phase) {
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    ctx.fillStyle = "#ffffff";
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    var k = parseInt(select.value, 10);
    ctx.font = "13px sans-serif";
    drawAxes();
    if (k >= 0 && modeMax[k] > 0) {
      var a = Math.sin(phase) * (amp.value / 100) * 0.25 * size / modeMax[k];
      var off = modes.displacements[k].map(function (c) {
        return c.map(function (d) { return [a * d[0], a * d[1], a * d[2]]; });
      });
      drawShape(null, true);
      drawShape(off, false);
      ctx.fillStyle = "#222";
      ctx.fillText("mode " + (k + 1) + ", " + modes.frequencies_hz[k].toFixed(4) + " Hz (displacement exaggerated)", 10, 18);
    } else {
      drawShape(null, false);
      ctx.fillStyle = "#222";
      ctx.fillText("undeformed, at the model's hinge angles", 10, 18);
    }
  }
  var t0 = null;
  var phase = Math.PI / 2;
  function tick(t) {
    if (t0 === null) { t0 = t; }
    if (animate.checked) { phase = 2 * Math.PI * ((t - t0) / 1500); }
    drawAt(phase);
    window.requestAnimationFrame(tick);
  }
  function selectMode(k) {
    select.value = String(k);
    document.querySelectorAll("tr.mode-row").forEach(function (r) {
      r.classList.toggle("selected", r.getAttribute("data-mode") === String(k));
    });
    drawAt(phase);
  }
  select.addEventListener("change", function () { selectMode(parseInt(select.value, 10)); });
  document.querySelectorAll("tr.mode-row").forEach(function (r) {
    r.addEventListener("click", function () {
      selectMode(parseInt(r.getAttribute("data-mode"), 10));
      canvas.scrollIntoView({ behavior: "smooth", block: "center" });
    });
  });
  document.getElementById("reset-view").addEventListener("click", function () { resetView(); drawAt(phase); });
  var drag = null;
  canvas.addEventListener("mousedown", function (e) { drag = { x: e.clientX, y: e.clientY, pan: e.shiftKey }; });
  window.addEventListener("mouseup", function () { drag = null; });
  window.addEventListener("mousemove", function (e) {
    if (!drag) { return; }
    var dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.x = e.clientX; drag.y = e.clientY;
    if (drag.pan) { view.pan[0] += dx; view.pan[1] += dy; } else {
      view.yaw += 0.01 * dx;
      view.pitch = Math.max(-1.55, Math.min(1.55, view.pitch + 0.01 * dy));
    }
    drawAt(phase);
  });
  canvas.addEventListener("wheel", function (e) {
    e.preventDefault();
    view.zoom *= Math.exp(-0.001 * e.deltaY);
    drawAt(phase);
  }, { passive: false });
  // for tests and scripted screenshots: pick a mode, draw a given phase
  // (drawAt keeps its phase: the animation loop redraws it while stopped)
  window.dasfaViewer = {
    selectMode: selectMode,
    drawAt: function (p) { phase = p; drawAt(p); },
    animate: animate
  };
  drawAt(phase);
  window.requestAnimationFrame(tick);
})();

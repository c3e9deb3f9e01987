// regiongrasp viewer: a small WebGL viewer for one generate output folder.
// Written for regiongrasp (Apache-2.0); no third-party code. The page's data block
// (#rg-data, JSON written by regiongrasp_cli/view/html.py) holds every mesh as base64
// arrays: positions quantised to uint16 in one shared box, faces as uint16/uint32.
(function () {
  "use strict";

  var state = {
    ready: false, error: null, graspNodes: 0, regionPoints: 0, patchFaces: 0, objectFaces: 0,
    selected: 0, mode: "one", frames: 0, webgl: null
  };
  window.regiongraspViewer = state;

  function fail(message) {
    state.error = String(message);
    document.body.setAttribute("data-error", state.error);
    var box = document.getElementById("rg-message");
    if (box) { box.textContent = state.error; box.style.display = "block"; }
  }

  // ---------- decoding ----------
  function bytes(b64) {
    var bin = atob(b64), out = new Uint8Array(bin.length);
    for (var i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
    return out;
  }
  function typed(b64, Type) {
    var raw = bytes(b64);
    return new Type(raw.buffer, raw.byteOffset, raw.byteLength / Type.BYTES_PER_ELEMENT);
  }
  function positions(b64, box) {  // uint16 xyz -> float32 scene units
    var q = typed(b64, Uint16Array), out = new Float32Array(q.length);
    for (var i = 0; i < q.length; i += 3) {
      out[i] = box.min[0] + q[i] * box.step[0];
      out[i + 1] = box.min[1] + q[i + 1] * box.step[1];
      out[i + 2] = box.min[2] + q[i + 2] * box.step[2];
    }
    return out;
  }
  function indices(b64, type) { return typed(b64, type === "u32" ? Uint32Array : Uint16Array); }

  function vertexNormals(pos, idx) {
    var n = new Float32Array(pos.length);
    for (var f = 0; f < idx.length; f += 3) {
      var a = idx[f] * 3, b = idx[f + 1] * 3, c = idx[f + 2] * 3;
      var ux = pos[b] - pos[a], uy = pos[b + 1] - pos[a + 1], uz = pos[b + 2] - pos[a + 2];
      var vx = pos[c] - pos[a], vy = pos[c + 1] - pos[a + 1], vz = pos[c + 2] - pos[a + 2];
      var nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
      n[a] += nx; n[a + 1] += ny; n[a + 2] += nz;
      n[b] += nx; n[b + 1] += ny; n[b + 2] += nz;
      n[c] += nx; n[c + 1] += ny; n[c + 2] += nz;
    }
    for (var i = 0; i < n.length; i += 3) {
      var l = Math.hypot(n[i], n[i + 1], n[i + 2]) || 1;
      n[i] /= l; n[i + 1] /= l; n[i + 2] /= l;
    }
    return n;
  }

  // ---------- small matrix helpers (column-major, like GL) ----------
  function perspective(fovy, aspect, near, far) {
    var f = 1 / Math.tan(fovy / 2), nf = 1 / (near - far);
    return [f / aspect, 0, 0, 0, 0, f, 0, 0, 0, 0, (far + near) * nf, -1, 0, 0, 2 * far * near * nf, 0];
  }
  function lookAt(eye, target, up) {
    var zx = eye[0] - target[0], zy = eye[1] - target[1], zz = eye[2] - target[2];
    var zl = Math.hypot(zx, zy, zz); zx /= zl; zy /= zl; zz /= zl;
    var xx = up[1] * zz - up[2] * zy, xy = up[2] * zx - up[0] * zz, xz = up[0] * zy - up[1] * zx;
    var xl = Math.hypot(xx, xy, xz) || 1; xx /= xl; xy /= xl; xz /= xl;
    var yx = zy * xz - zz * xy, yy = zz * xx - zx * xz, yz = zx * xy - zy * xx;
    return [xx, yx, zx, 0, xy, yy, zy, 0, xz, yz, zz, 0,
      -(xx * eye[0] + xy * eye[1] + xz * eye[2]), -(yx * eye[0] + yy * eye[1] + yz * eye[2]),
      -(zx * eye[0] + zy * eye[1] + zz * eye[2]), 1];
  }
  function multiply(a, b) {
    var o = new Array(16);
    for (var c = 0; c < 4; c++) for (var r = 0; r < 4; r++) {
      var s = 0;
      for (var k = 0; k < 4; k++) s += a[k * 4 + r] * b[c * 4 + k];
      o[c * 4 + r] = s;
    }
    return o;
  }

  // ---------- GL ----------
  var MESH_VS = [
    "attribute vec3 aPos; attribute vec3 aNormal; attribute float aWeight;",
    "uniform mat4 uMvp; uniform mat4 uView;",
    "varying vec3 vNormal; varying float vWeight; varying vec3 vViewPos;",
    "void main() {",
    "  vNormal = mat3(uView) * aNormal; vWeight = aWeight;",
    "  vViewPos = (uView * vec4(aPos, 1.0)).xyz;",
    "  gl_Position = uMvp * vec4(aPos, 1.0);",
    "}"].join("\n");
  var MESH_FS = [
    "precision mediump float;",
    "uniform vec3 uColor; uniform float uAlpha; uniform float uUseWeight;",
    "varying vec3 vNormal; varying float vWeight; varying vec3 vViewPos;",
    "void main() {",
    "  if (uUseWeight > 0.5 && vWeight < 0.5) discard;",
    "  vec3 n = normalize(vNormal);",
    "  vec3 l = normalize(vec3(-0.25, 0.45, 1.0));",
    "  float d = abs(dot(n, l));",
    "  vec3 v = normalize(-vViewPos); vec3 h = normalize(l + v);",
    "  float s = pow(max(abs(dot(n, h)), 0.0), 40.0) * 0.18;",
    "  gl_FragColor = vec4(uColor * (0.36 + 0.64 * d) + vec3(s), uAlpha);",
    "}"].join("\n");
  var POINT_VS = [
    "attribute vec3 aPos; attribute float aWeight;",
    "uniform mat4 uMvp; uniform float uSize;",
    "varying float vWeight;",
    "void main() { vWeight = aWeight; gl_Position = uMvp * vec4(aPos, 1.0); gl_PointSize = uSize; }"].join("\n");
  var POINT_FS = [
    "precision mediump float;",
    "uniform vec3 uColor; uniform vec3 uColor2;",
    "varying float vWeight;",
    "void main() {",
    "  vec2 c = gl_PointCoord - 0.5; if (dot(c, c) > 0.25) discard;",
    "  gl_FragColor = vec4(mix(uColor, uColor2, step(0.5, vWeight)), 1.0);",
    "}"].join("\n");

  function compile(gl, vs, fs) {
    function shader(type, src) {
      var s = gl.createShader(type);
      gl.shaderSource(s, src); gl.compileShader(s);
      if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error("shader: " + gl.getShaderInfoLog(s));
      return s;
    }
    var p = gl.createProgram();
    gl.attachShader(p, shader(gl.VERTEX_SHADER, vs));
    gl.attachShader(p, shader(gl.FRAGMENT_SHADER, fs));
    gl.linkProgram(p);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error("program: " + gl.getProgramInfoLog(p));
    var info = { program: p, attrib: {}, uniform: {} };
    ["aPos", "aNormal", "aWeight"].forEach(function (a) { info.attrib[a] = gl.getAttribLocation(p, a); });
    ["uMvp", "uView", "uColor", "uColor2", "uAlpha", "uUseWeight", "uSize"].forEach(function (u) {
      info.uniform[u] = gl.getUniformLocation(p, u);
    });
    return info;
  }

  function buffer(gl, target, data) {
    var b = gl.createBuffer();
    gl.bindBuffer(target, b); gl.bufferData(target, data, gl.STATIC_DRAW);
    return b;
  }

  function makeNode(gl, name, pos, idx, weight, color) {
    var node = { name: name, count: idx ? idx.length : pos.length / 3, color: color, visible: true };
    node.pos = buffer(gl, gl.ARRAY_BUFFER, pos);
    if (idx) {
      node.idx = buffer(gl, gl.ELEMENT_ARRAY_BUFFER, idx);
      node.idxType = idx instanceof Uint32Array ? gl.UNSIGNED_INT : gl.UNSIGNED_SHORT;
      node.normal = buffer(gl, gl.ARRAY_BUFFER, vertexNormals(pos, idx));
    }
    if (weight) node.weight = buffer(gl, gl.ARRAY_BUFFER, weight);
    return node;
  }

  function bindAttrib(gl, loc, buf, size) {
    if (loc < 0) return;
    if (buf) {
      gl.bindBuffer(gl.ARRAY_BUFFER, buf);
      gl.enableVertexAttribArray(loc);
      gl.vertexAttribPointer(loc, size, gl.FLOAT, false, 0, 0);
    } else {
      gl.disableVertexAttribArray(loc);
      gl.vertexAttrib1f(loc, 1.0);
    }
  }

  // ---------- UI ----------
  function fmt(value) {
    if (value === null || value === undefined) return "n/a";
    if (typeof value === "number") return Number.isInteger(value) ? String(value) : value.toPrecision(4);
    if (typeof value === "boolean") return value ? "yes" : "no";
    if (typeof value === "object") return JSON.stringify(value);
    return String(value);
  }

  function el(tag, attrs, text) {
    var e = document.createElement(tag);
    for (var k in attrs || {}) e.setAttribute(k, attrs[k]);
    if (text !== undefined) e.textContent = text;
    return e;
  }

  function start() {
    var data = JSON.parse(document.getElementById("rg-data").textContent);
    var canvas = document.getElementById("rg-canvas");
    var gl = canvas.getContext("webgl2", { antialias: true }) || canvas.getContext("webgl", { antialias: true });
    if (!gl) { fail("This browser has no WebGL, so the 3D view cannot be shown (the metrics are listed on the left)."); }
    state.webgl = gl ? (typeof WebGL2RenderingContext !== "undefined" && gl instanceof WebGL2RenderingContext ? 2 : 1) : 0;
    if (gl && state.webgl === 1 && !gl.getExtension("OES_element_index_uint") && data.indexTypes.indexOf("u32") >= 0) {
      fail("This browser's WebGL cannot draw meshes of more than 65,536 vertices.");
      gl = null;
    }
    buildPanel(data);
    if (!gl) {  // no 3D view, but the grasp list and the metrics still work
      state.select = function (i) {
        var n = data.grasps.length;
        if (!n) return;
        state.selected = ((i % n) + n) % n;
        showGrasp(data, state.selected);
      };
      document.getElementById("rg-list").addEventListener("click", function (e) {
        var t = e.target.closest("[data-grasp]");
        if (t) state.select(Number(t.getAttribute("data-grasp")));
      });
      state.select(0);
      markReady();
      return;
    }

    var meshProg = compile(gl, MESH_VS, MESH_FS), pointProg = compile(gl, POINT_VS, POINT_FS);
    var box = data.box, C = data.colors;
    var scene = { object: null, patch: null, points: null, anchor: null, hands: [] };
    if (data.object) {
      scene.object = makeNode(gl, "object", positions(data.object.positions, box),
        indices(data.object.indices, data.object.indexType), null, C.object);
      state.objectFaces = data.object.numFaces;
    }
    if (data.patch) {
      scene.patch = makeNode(gl, "region", positions(data.patch.positions, box),
        indices(data.patch.indices, data.patch.indexType),
        Float32Array.from(bytes(data.patch.weight), function (w) { return w / 255; }), C.region);
      state.patchFaces = data.patch.numFaces;
    }
    var labels = bytes(data.points.region);
    scene.points = makeNode(gl, "points", positions(data.points.positions, box), null,
      Float32Array.from(labels), C.object);
    state.regionPoints = labels.reduce(function (s, x) { return s + x; }, 0);
    scene.anchor = makeNode(gl, "anchor", new Float32Array(data.anchor), null, null, C.anchor);
    var handFaces = indices(data.hands.faces, data.hands.indexType);
    data.hands.vertices.forEach(function (b64, i) {
      scene.hands.push(makeNode(gl, data.grasps[i].name, positions(b64, box), handFaces, null, C.hand));
    });
    state.graspNodes = scene.hands.length;

    // ---------- camera ----------
    var cam = data.camera, ext = cam.radius;
    var view = { target: cam.target.slice(), yaw: Math.atan2(cam.back[1], cam.back[0]),
      pitch: Math.asin(Math.max(-1, Math.min(1, cam.back[2]))), dist: ext / Math.tan(0.5 * FOV) * 1.4 };
    var home = JSON.parse(JSON.stringify(view));
    var opts = { points: false, xray: false };
    var dirty = true;

    function eye() {
      var cp = Math.cos(view.pitch);
      return [view.target[0] + view.dist * cp * Math.cos(view.yaw), view.target[1] + view.dist * cp * Math.sin(view.yaw),
        view.target[2] + view.dist * Math.sin(view.pitch)];
    }

    function resize() {
      var dpr = window.devicePixelRatio || 1, w = canvas.clientWidth, h = canvas.clientHeight;
      if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
        canvas.width = Math.round(w * dpr); canvas.height = Math.round(h * dpr);
      }
    }

    function drawMesh(node, viewM, mvp, alpha, useWeight, color) {
      var u = meshProg.uniform, a = meshProg.attrib;
      bindAttrib(gl, a.aPos, node.pos, 3);
      bindAttrib(gl, a.aNormal, node.normal, 3);
      bindAttrib(gl, a.aWeight, node.weight || null, 1);
      gl.uniformMatrix4fv(u.uMvp, false, mvp);
      gl.uniformMatrix4fv(u.uView, false, viewM);
      gl.uniform3fv(u.uColor, color || node.color);
      gl.uniform1f(u.uAlpha, alpha);
      gl.uniform1f(u.uUseWeight, useWeight ? 1 : 0);
      gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, node.idx);
      gl.drawElements(gl.TRIANGLES, node.count, node.idxType, 0);
    }

    function drawPoints(node, mvp, size, c1, c2) {
      gl.useProgram(pointProg.program);
      var u = pointProg.uniform, a = pointProg.attrib;
      bindAttrib(gl, a.aPos, node.pos, 3);
      bindAttrib(gl, a.aWeight, node.weight || null, 1);
      gl.uniformMatrix4fv(u.uMvp, false, mvp);
      gl.uniform1f(u.uSize, size);
      gl.uniform3fv(u.uColor, c1); gl.uniform3fv(u.uColor2, c2);
      gl.drawArrays(gl.POINTS, 0, node.count);
    }

    function render() {
      dirty = false;
      resize();
      gl.viewport(0, 0, canvas.width, canvas.height);
      gl.clearColor(C.background[0], C.background[1], C.background[2], 1);
      gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
      gl.enable(gl.DEPTH_TEST);
      gl.disable(gl.CULL_FACE);
      var viewM = lookAt(eye(), view.target, [0, 0, 1]);
      var near = Math.max(view.dist * 0.01, 1e-6), far = view.dist + 20 * ext;
      var mvp = multiply(perspective(FOV, canvas.width / Math.max(1, canvas.height), near, far), viewM);
      var dpr = window.devicePixelRatio || 1;
      var sel = state.selected, mode = state.mode;
      gl.useProgram(meshProg.program);
      gl.disable(gl.BLEND); gl.depthMask(true);
      if (scene.hands.length) drawMesh(scene.hands[sel], viewM, mvp, 1, false);
      if (!opts.xray) {
        if (scene.object) drawMesh(scene.object, viewM, mvp, 1, false);
        if (scene.patch) {
          gl.enable(gl.POLYGON_OFFSET_FILL); gl.polygonOffset(-1, -2);
          drawMesh(scene.patch, viewM, mvp, 1, true);
          gl.disable(gl.POLYGON_OFFSET_FILL);
        }
      }
      var pointsShown = opts.points || !scene.object;
      if (pointsShown) drawPoints(scene.points, mvp, 3.2 * dpr, C.object, C.region);
      drawPoints(scene.anchor, mvp, 9 * dpr, C.anchor, C.anchor);
      // Overlay: the other hands as tinted glass, each in its own muted colour, so the
      // selected hand shows through. Each one gets a depth-only pass first, so only its
      // nearest surface is blended (no inner faces washing it out).
      gl.useProgram(meshProg.program);
      gl.enable(gl.BLEND); gl.blendFunc(gl.SRC_ALPHA, gl.ONE_MINUS_SRC_ALPHA);
      gl.depthFunc(gl.LEQUAL);
      if (mode === "all") {
        scene.hands.forEach(function (h, i) {
          if (i === sel) return;
          gl.colorMask(false, false, false, false); gl.depthMask(true);
          drawMesh(h, viewM, mvp, 1, false);
          gl.colorMask(true, true, true, true); gl.depthMask(false);
          drawMesh(h, viewM, mvp, 0.55, false, otherColor(i, scene.hands.length));
        });
      }
      gl.depthFunc(gl.LESS);
      // The x-ray object last, without writing depth.
      gl.depthMask(false);
      if (opts.xray) {
        // Darker than when solid: a pale grey at partial opacity vanishes on the white page.
        if (scene.patch) drawMesh(scene.patch, viewM, mvp, 0.7, true);
        if (scene.object) drawMesh(scene.object, viewM, mvp, 0.5, false, [0.32, 0.34, 0.4]);
      }
      gl.depthMask(true); gl.disable(gl.BLEND);
      state.frames += 1;
      document.body.setAttribute("data-frames", String(state.frames));
    }

    function request() {
      if (!dirty) { dirty = true; requestAnimationFrame(render); }
    }
    dirty = false;

    // ---------- input ----------
    var drag = null;
    canvas.addEventListener("pointerdown", function (e) {
      drag = { x: e.clientX, y: e.clientY, pan: e.button === 2 || e.shiftKey || e.ctrlKey };
      canvas.setPointerCapture(e.pointerId);
    });
    canvas.addEventListener("pointermove", function (e) {
      if (!drag) return;
      var dx = e.clientX - drag.x, dy = e.clientY - drag.y;
      drag.x = e.clientX; drag.y = e.clientY;
      if (drag.pan) {
        var s = view.dist * Math.tan(0.5 * FOV) * 2 / Math.max(1, canvas.clientHeight);
        var sy = Math.sin(view.yaw), cy = Math.cos(view.yaw), sp = Math.sin(view.pitch), cp = Math.cos(view.pitch);
        var right = [-sy, cy, 0], up = [-sp * cy, -sp * sy, cp];
        for (var k = 0; k < 3; k++) view.target[k] += s * (-dx * right[k] + dy * up[k]);
      } else {
        view.yaw -= dx * 0.008;
        view.pitch = Math.max(-1.55, Math.min(1.55, view.pitch + dy * 0.008));
      }
      request();
    });
    canvas.addEventListener("pointerup", function () { drag = null; });
    canvas.addEventListener("contextmenu", function (e) { e.preventDefault(); });
    canvas.addEventListener("wheel", function (e) {
      e.preventDefault();
      view.dist = Math.max(ext * 0.05, Math.min(ext * 40, view.dist * Math.exp(e.deltaY * 0.0012)));
      request();
    }, { passive: false });
    window.addEventListener("resize", request);

    state.select = function (i) {
      if (!scene.hands.length) return;
      state.selected = ((i % scene.hands.length) + scene.hands.length) % scene.hands.length;
      showGrasp(data, state.selected);
      request();
    };
    state.setMode = function (m) {
      state.mode = m === "all" ? "all" : "one";
      document.getElementById("rg-mode-" + state.mode).checked = true;
      request();
    };
    state.reset = function () { view = JSON.parse(JSON.stringify(home)); request(); };
    document.getElementById("rg-mode-one").addEventListener("change", function () { state.setMode("one"); });
    document.getElementById("rg-mode-all").addEventListener("change", function () { state.setMode("all"); });
    document.getElementById("rg-points").addEventListener("change", function (e) { opts.points = e.target.checked; request(); });
    document.getElementById("rg-xray").addEventListener("change", function (e) { opts.xray = e.target.checked; request(); });
    document.getElementById("rg-reset").addEventListener("click", state.reset);
    document.getElementById("rg-list").addEventListener("click", function (e) {
      var t = e.target.closest("[data-grasp]");
      if (t) state.select(Number(t.getAttribute("data-grasp")));
    });
    window.addEventListener("keydown", function (e) {
      if (e.key === "ArrowRight" || e.key === "j") state.select(state.selected + 1);
      else if (e.key === "ArrowLeft" || e.key === "k") state.select(state.selected - 1);
      else if (e.key === "a") state.setMode(state.mode === "all" ? "one" : "all");
      else if (e.key === "r") state.reset();
    });

    state.select(0);
    render();
    markReady();
  }

  var FOV = 40 * Math.PI / 180;

  // Muted blue-to-violet tones for the hands that are not selected (none near skin or orange).
  function otherColor(i, n) {
    var h = (190 + 120 * (n > 1 ? i / (n - 1) : 0)) / 360, s = 0.45, l = 0.42;
    function ch(t) {
      t = (t + 1) % 1;
      var q = l + s - l * s, p = 2 * l - q;
      if (t < 1 / 6) return p + (q - p) * 6 * t;
      if (t < 1 / 2) return q;
      if (t < 2 / 3) return p + (q - p) * (2 / 3 - t) * 6;
      return p;
    }
    return [ch(h + 1 / 3), ch(h), ch(h - 1 / 3)];
  }

  function buildPanel(data) {
    var info = document.getElementById("rg-info");
    data.info.forEach(function (row) {
      var tr = el("tr");
      tr.appendChild(el("th", {}, row[0]));
      tr.appendChild(el("td", {}, fmt(row[1])));
      info.appendChild(tr);
    });
    var list = document.getElementById("rg-list");
    data.grasps.forEach(function (g, i) {
      var b = el("button", { "data-grasp": String(i), type: "button", title: g.name }, String(i));
      list.appendChild(b);
    });
    document.getElementById("rg-count").textContent = data.grasps.length + " grasp" + (data.grasps.length === 1 ? "" : "s");
    if (!data.grasps.length) document.getElementById("rg-metrics-title").textContent = "No grasps in this folder";
  }

  // Holding values (metrics/holding.py) with readable names; every other key is shown as it is.
  var HOLD_LABELS = { epsilon: "epsilon (Ferrari-Canny)", force_closure: "force closure",
    grip_held: "grip: directions held", grip_success: "grip test passed", grip_max_cm: "grip: max displacement (cm)" };

  function metricText(k, value) {
    if (k === "grip_held" && typeof value === "number") return value + " / 6";
    return fmt(value);
  }

  function showGrasp(data, i) {
    var g = data.grasps[i];
    document.getElementById("rg-metrics-title").textContent = "Grasp " + i + " (" + g.name + ")";
    var table = document.getElementById("rg-metrics");
    table.textContent = "";
    var keys = Object.keys(g.metrics || {});
    if (!keys.length) {
      var tr = el("tr"); tr.appendChild(el("td", { colspan: "2" }, "no metrics recorded")); table.appendChild(tr);
    }
    keys.forEach(function (k) {
      var tr = el("tr");
      tr.appendChild(el("th", { title: k }, HOLD_LABELS[k] || k));
      tr.appendChild(el("td", {}, metricText(k, g.metrics[k])));
      table.appendChild(tr);
    });
    var buttons = document.querySelectorAll("#rg-list button");
    for (var b = 0; b < buttons.length; b++) buttons[b].classList.toggle("selected", b === i);
    document.body.setAttribute("data-selected", String(i));
  }

  function markReady() {
    state.ready = true;
    var b = document.body;
    b.setAttribute("data-ready", "1");
    b.setAttribute("data-grasp-nodes", String(state.graspNodes));
    b.setAttribute("data-region-points", String(state.regionPoints));
    b.setAttribute("data-patch-faces", String(state.patchFaces));
    b.setAttribute("data-webgl", String(state.webgl));
  }

  function boot() {
    try { start(); } catch (err) { fail("viewer error: " + (err && err.message ? err.message : err)); throw err; }
  }
  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", boot);
  else boot();
})();

// The report's 3-D view: builds the MeshCat scene from the embedded commands and plays each
// plan's stored poses (rlocp/report/view3d.py writes them). Nothing is fetched.
(function () {
  "use strict";
  var root = document.getElementById("view3d");
  var bar = document.getElementById("view3d-controls");
  var view = JSON.parse(document.getElementById("view3d-data").textContent);
  function bytes(b64) {
    var s = atob(b64), a = new Uint8Array(s.length);
    for (var i = 0; i < s.length; i++) a[i] = s.charCodeAt(i);
    return a;
  }
  var viewer = new MeshCat.Viewer(root);
  // MeshCat sizes its canvas to the window's height; the report's pane has its own
  var resize = viewer.set_3d_pane_size.bind(viewer);
  viewer.set_3d_pane_size = function () { resize(root.clientWidth, root.clientHeight); };
  viewer.set_3d_pane_size();
  var THREE = MeshCat.THREE;
  view.commands.forEach(function (c) { viewer.handle_command_bytearray(bytes(c)); });
  // a mesh drawn before (the other arm's) is copied, in its arm's colour
  var at = function (name) { return ["rlocp"].concat(name.split("/")).concat(["<object>"]); };
  view.clones.forEach(function (c) {
    var copy = viewer.scene_tree.find(at(c[1])).object.clone();
    copy.material = copy.material.clone();
    copy.material.color.setHex(c[2]);
    viewer.set_object(at(c[0]).slice(0, -1), copy);
  });
  var find = function (name) { return viewer.scene_tree.find(["rlocp"].concat(name.split("/"))).object; };
  var nodes = view.nodes.map(find);
  // the camera orbits the scene's centre: from above for a planar robot, obliquely for a spatial one
  var c = view.center, d = 1.3 * view.size;
  viewer.set_transform(["Cameras", "default"], [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, c[0], c[1], c[2], 1]);
  viewer.set_property(["Cameras", "default", "rotated", "<object>"], "position",
                      view.planar ? [0.001, d, 0.001] : [0.8 * d, 0.5 * d, 0.8 * d]);
  var plans = view.plans.map(function (p) {
    var group = new THREE.Group();
    p.paths.forEach(function (pts) {
      var g = new THREE.BufferGeometry();
      g.setAttribute("position", new THREE.Float32BufferAttribute(pts, 3));
      group.add(new THREE.Line(g, new THREE.LineBasicMaterial({ color: 0x333333 })));
    });
    group.visible = false;
    find("paths").add(group);
    var raw = p.data ? bytes(p.data) : new Uint8Array(0);
    var q = new Int16Array(raw.buffer), poses = new Float32Array(q.length);
    for (var i = 0; i < q.length; i++) {
      var j = i % 7;
      poses[i] = j < 3 ? view.center[j] + view.half * q[i] / 32767 : q[i] / 32767;
    }
    return { name: p.name, t: p.t, poses: poses, lines: group };
  });
  var current = null, playing = false, k = 0, last = null;
  var n = nodes.length;
  function show(i) {
    var p = current, off = i * n * 7;
    for (var j = 0; j < n; j++, off += 7) {
      nodes[j].position.set(p.poses[off], p.poses[off + 1], p.poses[off + 2]);
      nodes[j].quaternion.set(p.poses[off + 3], p.poses[off + 4], p.poses[off + 5], p.poses[off + 6]);
    }
    slider.value = i;
    clock.textContent = "t = " + p.t[i].toFixed(1) + " s";
    viewer.set_dirty();
  }
  function select(i) {
    if (current) current.lines.visible = false;
    current = plans[i];
    current.lines.visible = true;
    buttons.forEach(function (b, j) { b.style.fontWeight = j === i ? "bold" : "normal"; });
    slider.max = Math.max(current.t.length - 1, 0);
    k = 0;
    if (current.t.length) show(0); else clock.textContent = "no simulated motion";
  }
  function step(now) {
    if (playing && current && current.t.length > 1) {
      if (last !== null) {
        var T = current.t[current.t.length - 1] - current.t[0];
        var dt = (now - last) / 1000 * T / RLOCP_PLAY_SECONDS * Number(speed.value);
        var target = current.t[Math.min(k, current.t.length - 1)] + dt;
        while (k < current.t.length - 1 && current.t[k + 1] <= target) k++;
        if (k >= current.t.length - 1) { playing = false; play.textContent = "play"; }
        show(k);
      }
      last = now;
    } else {
      last = null;
    }
    requestAnimationFrame(step);
  }
  var buttons = plans.map(function (p, i) {
    var b = document.createElement("button");
    b.textContent = p.name;
    b.onclick = function () { select(i); };
    bar.appendChild(b);
    return b;
  });
  var play = document.createElement("button");
  play.textContent = "play";
  play.onclick = function () {
    if (!current || current.t.length < 2) return;
    if (k >= current.t.length - 1) k = 0;
    playing = !playing;
    play.textContent = playing ? "pause" : "play";
  };
  var slider = document.createElement("input");
  slider.type = "range"; slider.min = 0; slider.step = 1; slider.style.width = "40%";
  slider.oninput = function () { k = Number(slider.value); if (current && current.t.length) show(k); };
  var speed = document.createElement("select");
  [0.25, 0.5, 1, 2, 4].forEach(function (s) {
    var o = document.createElement("option"); o.value = s; o.textContent = s + "×"; if (s === 1) o.selected = true;
    speed.appendChild(o);
  });
  var clock = document.createElement("span");
  clock.style.margin = "0 1em";
  [document.createTextNode(" | "), play, slider, speed, clock].forEach(function (e) { bar.appendChild(e); });
  var first = plans.findIndex(function (p) { return p.name === RLOCP_FIRST; });
  if (plans.length) select(Math.max(first, 0));
  requestAnimationFrame(step);
  // for the report's test: the scene is built and drawn
  document.body.setAttribute("data-view3d", "ready " + n + " nodes " + plans.length + " plans");
})();

// The replay of a ropeplan trial: the world drawn with three.js from the trajectory embedded in the page
// (ropeplan.bench.replay), a timeline to scrub and play, the caption and the PlanGrasp candidates of the record.
(function () {
  "use strict";
  const T = THREE;
  const data = JSON.parse(document.getElementById("trial").textContent);
  const frames = data.frames;
  const nbody = data.bodies.length;

  function decode(text, Type) {
    const bytes = Uint8Array.from(atob(text), (c) => c.charCodeAt(0));
    return new Type(bytes.buffer);
  }
  const xpos = decode(data.arrays.xpos, Float32Array);
  const xquat = decode(data.arrays.xquat, Float32Array);
  const keypoint = decode(data.arrays.keypoint, Float32Array);
  const loopPoints = decode(data.arrays.loop_points, Float32Array);
  const loopStarts = decode(data.arrays.loop_starts, Int32Array);
  const frameLoops = decode(data.arrays.frame_loops, Int32Array);

  // the scene, z up as in MuJoCo
  const view = document.getElementById("view");
  const renderer = new T.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  view.appendChild(renderer.domElement);
  const scene = new T.Scene();
  scene.background = new T.Color(0xf2f2f0);
  const camera = new T.PerspectiveCamera(45, 1, 0.01, 100);
  camera.up.set(0, 0, 1);
  scene.add(new T.HemisphereLight(0xffffff, 0x666666, 2.0));
  const sun = new T.DirectionalLight(0xffffff, 1.5);
  sun.position.set(2, -3, 5);
  scene.add(sun);

  function material(rgba) {
    return new T.MeshStandardMaterial({
      color: new T.Color(rgba[0], rgba[1], rgba[2]),
      opacity: rgba[3],
      transparent: rgba[3] < 1,
      roughness: 0.7,
      metalness: 0.05,
    });
  }

  function geometry(geom) {
    const s = geom.size;
    let g;
    switch (geom.type) {
      case "box":
        return new T.BoxGeometry(2 * s[0], 2 * s[1], 2 * s[2]);
      case "sphere":
        return new T.SphereGeometry(s[0], 20, 14);
      case "ellipsoid":
        g = new T.SphereGeometry(1, 20, 14);
        g.scale(s[0], s[1], s[2]);
        return g;
      case "capsule":
        g = new T.CapsuleGeometry(s[0], 2 * s[1], 6, 14);
        g.rotateX(Math.PI / 2); // three's axis is y, MuJoCo's z
        return g;
      case "cylinder":
        g = new T.CylinderGeometry(s[0], s[0], 2 * s[1], 20);
        g.rotateX(Math.PI / 2);
        return g;
      case "plane":
        return new T.PlaneGeometry(2 * (s[0] || 2), 2 * (s[1] || 2));
      case "mesh": {
        const mesh = data.meshes[geom.mesh];
        g = new T.BufferGeometry();
        g.setAttribute("position", new T.BufferAttribute(decode(mesh.vertices, Float32Array), 3));
        g.setIndex(new T.BufferAttribute(new Uint32Array(decode(mesh.faces, Int32Array).buffer), 1));
        g.computeVertexNormals();
        return g;
      }
    }
    return null;
  }

  const bodies = [];
  for (let b = 0; b < nbody; b++) {
    const group = new T.Group();
    group.name = data.bodies[b];
    scene.add(group);
    bodies.push(group);
  }
  for (const geom of data.geoms) {
    const g = geometry(geom);
    if (g === null) continue;
    const mesh = new T.Mesh(g, material(geom.rgba));
    mesh.position.set(geom.pos[0], geom.pos[1], geom.pos[2]);
    mesh.quaternion.set(geom.quat[1], geom.quat[2], geom.quat[3], geom.quat[0]);
    if (geom.type === "plane") mesh.material.side = T.DoubleSide;
    bodies[geom.body].add(mesh);
  }

  // loops drawn as tubes of thin cylinders, one per segment
  const unitCylinder = new T.CylinderGeometry(1, 1, 1, 8);
  unitCylinder.translate(0, 0.5, 0);
  const yAxis = new T.Vector3(0, 1, 0);
  function polyline(group, points, closed, radius, mat) {
    const n = points.length / 3;
    const last = closed ? n : n - 1;
    for (let i = 0; i < last; i++) {
      const j = (i + 1) % n;
      const a = new T.Vector3(points[3 * i], points[3 * i + 1], points[3 * i + 2]);
      const b = new T.Vector3(points[3 * j], points[3 * j + 1], points[3 * j + 2]);
      const d = b.clone().sub(a);
      const length = d.length();
      if (length < 1e-9) continue;
      const segment = new T.Mesh(unitCylinder, mat);
      segment.position.copy(a);
      segment.quaternion.setFromUnitVectors(yAxis, d.divideScalar(length));
      segment.scale.set(radius, length, radius);
      group.add(segment);
    }
  }
  const skeletonMaterial = new T.MeshBasicMaterial({ color: 0x0d1a73 });
  const skeleton = new T.Group();
  for (const name of Object.keys(data.skeleton)) {
    polyline(skeleton, data.skeleton[name].flat(), true, 0.008, skeletonMaterial);
  }
  scene.add(skeleton);
  const goal = new T.Mesh(
    new T.SphereGeometry(data.goal.radius, 24, 16),
    new T.MeshBasicMaterial({ color: 0x1acc33, opacity: 0.3, transparent: true, depthWrite: false })
  );
  goal.position.set(...data.goal.point);
  scene.add(goal);
  const tip = new T.Mesh(new T.SphereGeometry(0.02, 16, 12), new T.MeshBasicMaterial({ color: 0xe60d0d }));
  scene.add(tip);
  const graspLoops = new T.Group();
  graspLoops.renderOrder = 10;
  scene.add(graspLoops);

  const PALETTE = ["#e61a1a", "#1a73f2", "#f29900", "#991acc", "#00a68c"];
  const UNLINKED = "#404040";
  // grasp loops run inside the arms and under the floor: drawn over everything, so that the topology shows
  const loopMaterials = {};
  function loopMaterial(colour) {
    if (!(colour in loopMaterials)) {
      loopMaterials[colour] = new T.MeshBasicMaterial({ color: colour, depthTest: false, transparent: true, opacity: 0.8 });
    }
    return loopMaterials[colour];
  }

  // the signature as the record writes it: sorted elements, JSON with ", " between items
  function text(value) {
    return JSON.stringify(value).replace(/,/g, ", ");
  }
  function loopColours(frame) {
    const seen = {};
    return frames[frame].loop_h.map((h) => {
      if (!h.some((x) => x !== 0)) return UNLINKED;
      const key = h.join(",");
      if (!(key in seen)) seen[key] = PALETTE[Object.keys(seen).length % PALETTE.length];
      return seen[key];
    });
  }

  // orbit (left drag), pan (right drag or shift), zoom (wheel) around a target
  const target = new T.Vector3(...data.view.target);
  const orbit = { azimuth: data.view.azimuth, elevation: data.view.elevation, distance: data.view.distance };
  function placeCamera() {
    const ce = Math.cos(orbit.elevation);
    camera.position.set(
      target.x + orbit.distance * ce * Math.cos(orbit.azimuth),
      target.y + orbit.distance * ce * Math.sin(orbit.azimuth),
      target.z + orbit.distance * Math.sin(orbit.elevation)
    );
    camera.lookAt(target);
    draw();
  }
  let drag = null;
  renderer.domElement.addEventListener("contextmenu", (e) => e.preventDefault());
  renderer.domElement.addEventListener("pointerdown", (e) => {
    drag = { x: e.clientX, y: e.clientY, pan: e.button === 2 || e.shiftKey };
    renderer.domElement.setPointerCapture(e.pointerId);
  });
  renderer.domElement.addEventListener("pointerup", () => (drag = null));
  renderer.domElement.addEventListener("pointermove", (e) => {
    if (drag === null) return;
    const dx = e.clientX - drag.x;
    const dy = e.clientY - drag.y;
    drag.x = e.clientX;
    drag.y = e.clientY;
    if (drag.pan) {
      const right = new T.Vector3().setFromMatrixColumn(camera.matrix, 0);
      const up = new T.Vector3().setFromMatrixColumn(camera.matrix, 1);
      const scale = orbit.distance / renderer.domElement.clientHeight;
      target.addScaledVector(right, -dx * scale).addScaledVector(up, dy * scale);
    } else {
      orbit.azimuth -= dx * 0.008;
      orbit.elevation = Math.max(-1.55, Math.min(1.55, orbit.elevation + dy * 0.008));
    }
    placeCamera();
  });
  renderer.domElement.addEventListener(
    "wheel",
    (e) => {
      e.preventDefault();
      orbit.distance = Math.max(0.1, Math.min(50, orbit.distance * Math.exp(e.deltaY * 0.001)));
      placeCamera();
    },
    { passive: false }
  );

  // the timeline, its markers, the caption and the candidates
  const slider = document.getElementById("timeline");
  const caption = document.getElementById("caption");
  const candidates = document.getElementById("candidates");
  const play = document.getElementById("play");
  slider.max = String(frames.length - 1);
  const markerBar = document.getElementById("markers");
  for (const marker of data.markers) {
    const tick = document.createElement("button");
    tick.className = "marker " + marker.kind;
    tick.style.left = (100 * marker.frame) / Math.max(1, frames.length - 1) + "%";
    tick.title = marker.label;
    tick.dataset.frame = String(marker.frame);
    tick.addEventListener("click", () => show(marker.frame));
    markerBar.appendChild(tick);
  }
  const legend = document.getElementById("legend");
  for (const marker of data.markers) {
    const item = document.createElement("li");
    item.className = marker.kind;
    item.textContent = marker.label;
    item.addEventListener("click", () => show(marker.frame));
    legend.appendChild(item);
  }

  // the chosen candidate first, then the feasible ones by cost, then the rejected ones
  const STATUS_ORDER = { ok: 0, infeasible: 1, unchanged: 2, "not simulated": 3 };
  function ranked(results) {
    const cost = (r) => (r.cost === null ? Infinity : r.cost);
    return results
      .slice()
      .sort((a, b) => b.chosen - a.chosen || STATUS_ORDER[a.status] - STATUS_ORDER[b.status] || cost(a) - cost(b));
  }
  function candidateTable(call) {
    const rows = ranked(call.results).map((r) => {
      const what = Object.keys(r.strategy)
        .map((g) => g + " " + r.strategy[g] + (r.locs[g] === null ? "" : " @" + r.locs[g].toFixed(2)))
        .join(", ");
      const cost = r.cost === null ? "∞" : r.cost.toFixed(2);
      const sig = r.signature === null ? "" : JSON.stringify(r.signature);
      return (
        "<tr class='" + (r.chosen ? "chosen" : r.status.replace(/ /g, "-")) + "'><td>" + (r.chosen ? "★" : "") +
        "</td><td>" + what + "</td><td>" + (r.status === "ok" ? "ok" : r.reason) +
        "</td><td>" + cost + "</td><td>" + sig + "</td></tr>"
      );
    });
    return (
      "<p>PlanGrasp at iteration " + call.iteration + ": " + call.results.length + " candidates" +
      (call.best_cost === null ? ", none feasible" : ", best cost " + call.best_cost.toFixed(2)) + "</p>" +
      "<table><tr><th></th><th>candidate</th><th>outcome (why rejected)</th><th>cost</th><th>G_L</th></tr>" +
      rows.join("") + "</table>"
    );
  }

  let current = 0;
  function show(frame) {
    current = Math.max(0, Math.min(frames.length - 1, frame | 0));
    slider.value = String(current);
    const f = frames[current];
    for (let b = 0; b < nbody; b++) {
      const i = current * nbody + b;
      bodies[b].position.set(xpos[3 * i], xpos[3 * i + 1], xpos[3 * i + 2]);
      bodies[b].quaternion.set(xquat[4 * i + 1], xquat[4 * i + 2], xquat[4 * i + 3], xquat[4 * i]);
    }
    tip.position.set(keypoint[3 * current], keypoint[3 * current + 1], keypoint[3 * current + 2]);
    graspLoops.clear();
    const colours = loopColours(current);
    for (let k = frameLoops[current]; k < frameLoops[current + 1]; k++) {
      const points = loopPoints.subarray(3 * loopStarts[k], 3 * loopStarts[k + 1]);
      polyline(graspLoops, points, true, 0.008, loopMaterial(colours[k - frameLoops[current]]));
    }
    const grasps = Object.keys(f.grasps)
      .map((g) => g + " " + (f.grasps[g] === null ? "free" : f.grasps[g].toFixed(2)))
      .join(", ");
    const loops = f.loop_h
      .map((h, k) => "<span style='color:" + colours[k] + "'>■</span> " + text(h))
      .join("  ");
    caption.innerHTML =
      "<b id='caption-line'>iteration " + f.iteration + " | " + f.phase + " | G_L " + text(f.signature) + "</b>" +
      "<br>t = " + f.time.toFixed(1) + " s simulated; grasps: " + grasps + (loops ? "<br>grasp loops: " + loops : "");
    // a call is shown from the state it planned from (its marker) through the frames of its iteration
    const planning = data.regrasps.find((r) => r.frame === current);
    const call = planning || data.regrasps.find((r) => r.iteration === f.iteration);
    candidates.innerHTML = call ? candidateTable(call) : "<p>No PlanGrasp call at this iteration.</p>";
    if (planning) caption.innerHTML += "<br>PlanGrasp plans from this state (iteration " + planning.iteration + ")";
    draw();
  }

  function draw() {
    renderer.render(scene, camera);
  }
  function resize() {
    const w = view.clientWidth;
    const h = view.clientHeight;
    renderer.setSize(w, h);
    camera.aspect = w / Math.max(1, h);
    camera.updateProjectionMatrix();
    draw();
  }
  window.addEventListener("resize", resize);
  slider.addEventListener("input", () => show(Number(slider.value)));

  let timer = null;
  play.addEventListener("click", () => {
    if (timer !== null) {
      clearInterval(timer);
      timer = null;
      play.textContent = "▶ play";
      return;
    }
    if (current >= frames.length - 1) show(0);
    play.textContent = "❚❚ pause";
    timer = setInterval(() => {
      if (current >= frames.length - 1) {
        play.click();
        return;
      }
      show(current + 1);
    }, 1000 / data.fps);
  });
  document.addEventListener("keydown", (e) => {
    if (e.key === "ArrowRight") show(current + 1);
    else if (e.key === "ArrowLeft") show(current - 1);
    else if (e.key === " ") play.click();
  });

  window.replay = { show, frames: frames.length, markers: data.markers };
  resize();
  placeCamera();
  show(0);
  document.body.dataset.ready = "true";
})();

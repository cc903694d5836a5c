// Plays one recorded episode decision by decision over its background picture (piprl/experiments/replay.py).
(function () {
  "use strict";
  const data = document.getElementById("episode");
  if (!data) { return; }
  const ep = JSON.parse(data.textContent);
  const colours = ep.colours;  // by link state: outage, LOS, 1-NLOS, 2+-NLOS
  const names = ep.class_names;
  const svg = "http://www.w3.org/2000/svg";
  const path = document.getElementById("path");
  const robot = document.getElementById("robot");
  const marks = document.getElementById("waypoints");
  const slider = document.getElementById("step");
  const status = document.getElementById("status");
  const button = document.getElementById("play");
  ep.decisions.forEach(function (d) {
    const c = document.createElementNS(svg, "circle");
    c.setAttribute("cx", d.waypoint[0]);
    c.setAttribute("cy", -d.waypoint[1]);
    c.setAttribute("r", 0.12);
    c.setAttribute("fill", colours[d.link_state]);
    c.setAttribute("stroke", "white");
    c.setAttribute("stroke-width", 0.03);
    marks.appendChild(c);
  });
  function show(k) {
    const end = k === 0 ? 0 : ep.decisions[k - 1].at;
    path.setAttribute("points", ep.path_xy_m.slice(0, end + 1).map(function (p) { return p[0] + "," + (-p[1]); }).join(" "));
    const here = ep.path_xy_m[end];
    robot.setAttribute("cx", here[0]);
    robot.setAttribute("cy", -here[1]);
    Array.prototype.forEach.call(marks.children, function (c, i) { c.style.display = i < k ? "" : "none"; });
    if (k === 0) {
      status.textContent = "start";
    } else {
      const d = ep.decisions[k - 1];
      status.textContent = "decision " + k + " of " + ep.decisions.length + ": " + d.why + ", waypoint (" +
        d.waypoint[0].toFixed(2) + ", " + d.waypoint[1].toFixed(2) + ") m, link state read " + names[d.link_state] +
        ", " + d.at + " actions";
    }
  }
  let timer = null;
  function stop() { clearInterval(timer); timer = null; button.textContent = "Play"; }
  button.addEventListener("click", function () {
    if (timer !== null) { stop(); return; }
    if (Number(slider.value) >= ep.decisions.length) { slider.value = 0; }
    button.textContent = "Pause";
    timer = setInterval(function () {
      const k = Number(slider.value) + 1;
      slider.value = k;
      show(k);
      if (k >= ep.decisions.length) { stop(); }
    }, 400);
  });
  slider.addEventListener("input", function () { stop(); show(Number(slider.value)); });
  show(Number(slider.value));
}());

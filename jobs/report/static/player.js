/* A stick-figure player of a spliced motion, drawn on a <canvas>.
 *
 * `splice` is one entry of a featured pair's data: `frames` (frame numbers of the spliced file,
 * at most 30 a second, the seam among them), `positions` (per frame, the joints' x, y, z in
 * file units, flat), `bones` ([joint, parent] pairs), `up` ("y" or "z"), `seam` (the last
 * frame of A), `blend` (frames after it that fade A's pose into B's) and `frame_rate`.
 *
 * The view is an orthographic camera turned 60 degrees about the vertical axis and 15 degrees
 * down, that follows the body; the floor path of the body's centre is drawn in grey. Controls:
 * play/pause, a scrub bar (its mark is the seam), speed, and a jump to the seam.
 */
"use strict";

class StickFigurePlayer {
  constructor(container, splice, names, downloads) {
    this.splice = splice;
    this.names = names;
    this.index = 0;
    this.playing = false;
    this.speed = 1;
    this.seamIndex = splice.frames.indexOf(splice.seam);
    this.points = splice.positions.map((flat) => this.toView(flat));
    this.build(container, downloads);
    this.measure();
    this.draw();
  }

  // (x, y, z) in the file's axes -> Z-up (a Y-up file turns by (x, y, z) -> (x, -z, y)).
  toView(flat) {
    const points = [];
    for (let k = 0; k < flat.length; k += 3) {
      const [x, y, z] = [flat[k], flat[k + 1], flat[k + 2]];
      points.push(this.splice.up === "y" ? [x, -z, y] : [x, y, z]);
    }
    return points;
  }

  build(container, downloads) {
    const s = this.splice;
    const title = document.createElement("h3");
    title.textContent = "family " + s.family + ": " + this.names[0] + " → " + this.names[1] +
      " (cut at A " + s.cut[0] + ", B " + s.cut[1] + " library frames; " + s.n_frames + " frames at " +
      Number(s.frame_rate.toFixed(3)) + " fps)";
    this.canvas = document.createElement("canvas");
    this.canvas.width = 480;
    this.canvas.height = 360;
    this.canvas.className = "stick-figure";
    const controls = document.createElement("div");
    controls.className = "controls";
    this.button = this.control(controls, "button", {type: "button", class: "play"}, "play");
    this.button.addEventListener("click", () => (this.playing ? this.pause() : this.play()));
    const scrub = document.createElement("span");
    scrub.className = "scrub";
    this.bar = this.control(scrub, "input", {type: "range", min: "0", max: String(s.frames.length - 1), value: "0",
                                             "aria-label": "frame"});
    this.bar.addEventListener("input", () => { this.pause(); this.setIndex(Number(this.bar.value)); });
    const mark = document.createElement("span");
    mark.className = "seam-mark";
    mark.title = "seam";
    mark.style.left = (100 * this.seamIndex / Math.max(s.frames.length - 1, 1)) + "%";
    scrub.append(mark);
    controls.append(scrub);
    this.speedBox = this.control(controls, "select", {"aria-label": "speed"});
    for (const v of [0.25, 0.5, 1, 2]) {
      const option = document.createElement("option");
      option.value = String(v);
      option.textContent = v + "×";
      option.selected = v === 1;
      this.speedBox.append(option);
    }
    this.speedBox.addEventListener("change", () => { this.speed = Number(this.speedBox.value); });
    const seam = this.control(controls, "button", {type: "button", class: "to-seam"}, "go to seam");
    seam.addEventListener("click", () => { this.pause(); this.setIndex(this.seamIndex); });
    this.label = this.control(controls, "span", {class: "frame-label"}, "");
    const links = document.createElement("p");
    downloads.forEach((a, k) => { if (k) links.append(" · "); links.append(a); });
    container.append(title, this.canvas, controls, links);
  }

  control(parent, tag, attrs, text) {
    const node = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, v);
    if (text) node.textContent = text;
    parent.append(node);
    return node;
  }

  // Camera size and floor from all frames: the view box is about twice the body's height.
  measure() {
    let floor = Infinity, height = 0;
    this.centres = this.points.map((frame) => {
      let low = Infinity, high = -Infinity, cx = 0, cy = 0;
      for (const [x, y, z] of frame) { low = Math.min(low, z); high = Math.max(high, z); cx += x; cy += y; }
      floor = Math.min(floor, low);
      height = Math.max(height, high - low);
      return [cx / frame.length, cy / frame.length];
    });
    this.floor = floor;
    this.scale = this.canvas.height / Math.max(1.6 * height, 1e-9);
  }

  project([x, y, z], [cx, cy]) {
    const az = -Math.PI / 3, el = Math.PI / 12;
    const dx = x - cx, dy = y - cy;
    const across = dx * Math.cos(az) + dy * Math.sin(az);
    const depth = -dx * Math.sin(az) + dy * Math.cos(az);
    const up = (z - this.floor) * Math.cos(el) - depth * Math.sin(el);
    return [this.canvas.width / 2 + across * this.scale, this.canvas.height * 0.85 - up * this.scale];
  }

  part(frame) {
    const s = this.splice;
    return frame <= s.seam ? "A" : frame <= s.seam + s.blend ? "blend" : "B";
  }

  draw() {
    const context = this.canvas.getContext("2d");
    const frame = this.splice.frames[this.index];
    const centre = this.centres[this.index];
    const colors = {A: "#1f77b4", blend: "#8e44ad", B: "#ff7f0e"};
    context.fillStyle = "#fcfcfc";
    context.fillRect(0, 0, this.canvas.width, this.canvas.height);
    context.strokeStyle = "#bbb";
    context.lineWidth = 1;
    context.beginPath();
    this.centres.forEach(([x, y], k) => {
      const [u, v] = this.project([x, y, this.floor], centre);
      if (k) context.lineTo(u, v); else context.moveTo(u, v);
    });
    context.stroke();
    const [su, sv] = this.project([...this.centres[this.seamIndex], this.floor], centre);
    context.fillStyle = colors.blend;
    context.fillRect(su - 3, sv - 3, 6, 6);
    const points = this.points[this.index].map((p) => this.project(p, centre));
    context.strokeStyle = colors[this.part(frame)];
    context.lineWidth = 3;
    context.lineCap = "round";
    context.beginPath();
    for (const [joint, parent] of this.splice.bones) {
      context.moveTo(points[joint][0], points[joint][1]);
      context.lineTo(points[parent][0], points[parent][1]);
    }
    context.stroke();
    const label = {A: this.names[0], blend: "blend", B: this.names[1]}[this.part(frame)];
    this.label.textContent = "frame " + frame + " of " + this.splice.n_frames + ": " + label +
      (frame === this.splice.seam ? " (seam)" : "");
    this.bar.value = String(this.index);
  }

  setIndex(k) {
    this.index = Math.min(Math.max(Math.round(k), 0), this.splice.frames.length - 1);
    this.time = this.splice.frames[this.index] / this.splice.frame_rate;
    this.draw();
  }

  play() {
    if (this.playing) return;
    this.playing = true;
    this.button.textContent = "pause";
    const frames = this.splice.frames, rate = this.splice.frame_rate;
    if (this.index === frames.length - 1) this.setIndex(0);
    this.time = frames[this.index] / rate;
    let last = null;
    const step = (now) => {
      if (!this.playing) return;
      if (last !== null) this.time += (now - last) / 1000 * this.speed;
      last = now;
      let k = this.index;
      while (k + 1 < frames.length && frames[k + 1] / rate <= this.time) k += 1;
      if (k === frames.length - 1 && this.time > frames[k] / rate + 0.5) {  // loop after half a second
        k = 0;
        this.time = frames[0] / rate;
      }
      if (k !== this.index) { this.index = k; this.draw(); }
      requestAnimationFrame(step);
    };
    requestAnimationFrame(step);
  }

  pause() {
    this.playing = false;
    this.button.textContent = "play";
  }

  /** The shown frame and its joints in the file's axes and units (for tests and the console). */
  state() {
    const flat = this.splice.positions[this.index], joints = [];
    for (let k = 0; k < flat.length; k += 3) joints.push([flat[k], flat[k + 1], flat[k + 2]]);
    return {index: this.index, frame: this.splice.frames[this.index], part: this.part(this.splice.frames[this.index]),
            playing: this.playing, names: this.splice.joints, positions: joints};
  }
}

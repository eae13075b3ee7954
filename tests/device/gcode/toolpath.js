// Prints every linear move of a G-code file as JSON lines, read by cncjs' gcode-toolpath (an
// interpreter written apart from crdbrd): {"motion":"G1","spindle":"M4","x1":..,"y1":..,"x2":..,"y2":..}
const fs = require('fs');
const Toolpath = require('gcode-toolpath');

const file = process.argv[2];
const out = [];
const toolpath = new Toolpath({
  addLine: (modal, v1, v2) => {
    out.push(JSON.stringify({ motion: modal.motion, spindle: modal.spindle, units: modal.units,
      distance: modal.distance, x1: v1.x, y1: v1.y, x2: v2.x, y2: v2.y }));
  },
  addArcCurve: (modal, v1, v2, v0) => {
    out.push(JSON.stringify({ motion: modal.motion, arc: true }));
  },
});
toolpath.loadFromString(fs.readFileSync(file, 'utf8'), (err) => {
  if (err) {
    console.error(err);
    process.exit(1);
  }
  process.stdout.write(out.join('\n') + '\n');
});

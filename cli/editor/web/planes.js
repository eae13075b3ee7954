// Plane arithmetic for the design editor, without three.js: a plane is {normal: [x, y, z] (unit),
// offset: d} (the points p with normal·p = d, millimetres, design coordinates, z up).

export const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
export const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
export const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
export const scale = (a, k) => [a[0] * k, a[1] * k, a[2] * k];
export const length = (a) => Math.hypot(a[0], a[1], a[2]);

/// a scaled to length 1 (null for a zero vector).
export function normalize(a) {
  const l = length(a);
  return l > 1e-12 ? scale(a, 1 / l) : null;
}

/// A deep copy.
export const clonePlane = (p) => ({ normal: [...p.normal], offset: p.offset });

/// The plane with normal `n` through point `p`.
export function planeThrough(n, p) {
  const u = normalize(n);
  return { normal: u, offset: dot(u, p) };
}

/// The plane through p whose normal is the named axis ('x', 'y', 'z').
export function axisPlane(axis, p) {
  const n = { x: [1, 0, 0], y: [0, 1, 0], z: [0, 0, 1] }[axis];
  return { normal: n, offset: dot(n, p) };
}

/// Two in-plane unit axes (a, b) with a × b = normal: `a` is horizontal (perpendicular to z)
/// unless the plane is nearly horizontal, then it lies along y. Rotating about `a` ("tilt")
/// keeps `a` itself, so repeated tilts turn about one fixed axis.
export function inPlaneAxes(normal) {
  const ref = Math.abs(normal[2]) < 0.9 ? [0, 0, 1] : [1, 0, 0];
  const a = normalize(cross(normal, ref));
  const b = cross(normal, a);
  return { a, b };
}

/// The point of the plane nearest to c.
export function project(plane, c) {
  return add(c, scale(plane.normal, plane.offset - dot(plane.normal, c)));
}

/// v rotated about the unit axis k by `rad` (Rodrigues).
export function rotate(v, k, rad) {
  const c = Math.cos(rad), s = Math.sin(rad);
  const kxv = cross(k, v);
  const kv = dot(k, v) * (1 - c);
  return [v[0] * c + kxv[0] * s + k[0] * kv, v[1] * c + kxv[1] * s + k[1] * kv, v[2] * c + kxv[2] * s + k[2] * kv];
}

/// The plane turned by `degrees` about its in-plane axis `which` ('a': tilt, 'b': turn) through
/// the point of the plane nearest to `centre` (the mesh's centre): the plane stays where it cuts.
export function rotatePlane(plane, which, degrees, centre) {
  const axes = inPlaneAxes(plane.normal);
  const pivot = project(plane, centre);
  const n = normalize(rotate(plane.normal, axes[which], (degrees * Math.PI) / 180));
  return { normal: cleanNormal(n), offset: dot(n, pivot) };
}

/// Components within 1e-12 of 0 or ±1 snapped there (axis planes stay exact after a round trip
/// of rotations).
function cleanNormal(n) {
  return n.map((x) => (Math.abs(x) < 1e-12 ? 0 : Math.abs(Math.abs(x) - 1) < 1e-12 ? Math.sign(x) : x));
}

/// The normal typed by the operator made unit; null when it is zero or not numbers.
export function parseNormal(xyz) {
  if (xyz.some((x) => !Number.isFinite(x))) return null;
  return normalize(xyz);
}

/// Deletes plane i: the first plane index follows (-1 when the first plane was deleted).
export function removePlane(planes, firstPlane, i) {
  const out = planes.filter((_, j) => j !== i);
  const first = firstPlane === i ? -1 : firstPlane > i ? firstPlane - 1 : firstPlane;
  return { planes: out, firstPlane: first };
}

/// A short text for a normal: an axis name when it is one, else the rounded components.
export function normalText(n) {
  const names = ['x', 'y', 'z'];
  for (let k = 0; k < 3; k++) if (Math.abs(Math.abs(n[k]) - 1) < 1e-9) return (n[k] < 0 ? '-' : '') + names[k];
  return '(' + n.map((x) => x.toFixed(2)).join(', ') + ')';
}

// backhoe-bench failure viewer. Bundled with three.js into one classic script (dist/viewer.js)
// so the page opens from the file system: Chromium refuses ES module imports and fetch() over
// file://, so the page carries its glTF binary as base64 in <script id="backhoe-glb"> and this
// script parses it in memory.
//
// Page contract (written by core/export/viewer_page.cpp from bench/viewer/template.html):
//   <canvas id="backhoe-canvas">            the 3D view
//   <script id="backhoe-glb">               base64 of failure.glb
//   <input type="checkbox" data-layer=NAME>  one per layer; NAME is the glTF node name
//   <body data-viewer-status=...>           set here: "loaded", or "error: <why>"
import * as THREE from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';

function decodeBase64(text) {
  const binary = atob(text.replace(/\s+/g, ''));
  const bytes = new Uint8Array(binary.length);
  for (let i = 0; i < binary.length; ++i) bytes[i] = binary.charCodeAt(i);
  return bytes.buffer;
}

function setStatus(status) {
  document.body.dataset.viewerStatus = status;
  const el = document.getElementById('backhoe-status');
  if (el) el.textContent = status;
}

function start() {
  const canvas = document.getElementById('backhoe-canvas');
  const glb = document.getElementById('backhoe-glb');
  if (!canvas || !glb) {
    setStatus('error: the page has no canvas or no embedded glTF');
    return;
  }
  let renderer;
  try {
    renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
  } catch (e) {
    setStatus('error: WebGL is not available: ' + e.message);
    return;
  }
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xdde6ee);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x6b5a48, 1.3));
  const sun = new THREE.DirectionalLight(0xffffff, 1.6);
  sun.position.set(0.4, 1.0, 0.3);
  scene.add(sun);

  const camera = new THREE.PerspectiveCamera(45, 1, 0.05, 2000);
  const controls = new OrbitControls(camera, canvas);
  const render = () => renderer.render(scene, camera);
  controls.addEventListener('change', render);

  const resize = () => {
    const w = canvas.clientWidth || window.innerWidth;
    const h = canvas.clientHeight || window.innerHeight;
    renderer.setSize(w, h, false);
    camera.aspect = w / Math.max(1, h);
    camera.updateProjectionMatrix();
    render();
  };
  window.addEventListener('resize', resize);

  new GLTFLoader().parse(
    decodeBase64(glb.textContent),
    '',
    (gltf) => {
      const root = gltf.scene;
      scene.add(root);
      // Layers are the glTF nodes named like the checkboxes; toggling one hides its node.
      const layers = new Map();
      root.traverse((node) => {
        if (node.name && !layers.has(node.name)) layers.set(node.name, node);
        if (node.isMesh && node.material) node.material.side = THREE.DoubleSide;
      });
      let bound = 0;
      document.querySelectorAll('input[data-layer]').forEach((box) => {
        const node = layers.get(box.dataset.layer);
        if (!node) {
          box.disabled = true;
          return;
        }
        ++bound;
        node.visible = box.checked;
        box.addEventListener('change', () => {
          node.visible = box.checked;
          render();
        });
      });
      // Frame the robot and what it did: the focus box (the arm's reach) when present,
      // else everything.
      const focus = layers.get('robot_start') || root;
      const box = new THREE.Box3().setFromObject(focus);
      const all = new THREE.Box3().setFromObject(root);
      if (focus !== root) box.expandByScalar(4.0).intersect(all);
      const center = box.getCenter(new THREE.Vector3());
      const radius = Math.max(1.0, box.getSize(new THREE.Vector3()).length() / 2);
      camera.position.copy(center).add(new THREE.Vector3(-1.1, 0.9, 1.3).multiplyScalar(radius));
      camera.near = radius / 100;
      camera.far = radius * 100;
      controls.target.copy(center);
      controls.update();
      resize();
      setStatus('loaded');
      document.body.dataset.viewerLayers = String(bound);
    },
    (err) => setStatus('error: cannot parse the embedded glTF: ' + (err && err.message)),
  );
  resize();
}

if (document.readyState === 'loading') {
  document.addEventListener('DOMContentLoaded', start);
} else {
  start();
}

// Generated from envpaint/server/protocol.schema.json by scripts/gen-protocol.mjs.
// Do not edit: run `npm run gen:protocol`.

/**
 * The one definition of the designer's WebSocket messages. Client messages are JSON text frames. Server messages are JSON text frames, or binary frames (see docs/protocol.md) whose JSON header is described here and whose arrays follow it. web/src/protocol.gen.ts is generated from this file; a test keeps the two in step. x-protocol-version: the version hello and welcome carry; raise it with any change the other side cannot ignore. On each client message, x-lane says how the server schedules it (docs/server.md, The session): now (answered at once on the loop), edit (in order on the design's one worker, superseding any pending preview and drag target), read (in order on the worker, superseding nothing), preview (only the newest pending one is solved), drag (only the newest pending target is aimed at); x-changes-lights: an edit whose lights are sent (early, before its autosave, then in full after it); x-precomputes: an edit that may precompute (progress, precompute.cancel, confirm).
 */
export type EnvpaintProtocol = ClientMessage | ServerMessage;
export type ClientMessage =
  | Hello
  | StrokeAdd
  | StrokePreview
  | StrokeUpdate
  | StrokeRemove
  | OrphansRemove
  | Undo
  | LightAdd
  | LightUpdate
  | LightDrag
  | LightRemove
  | LightPresetApply
  | Redo
  | RotateStart
  | RotateMove
  | RotateEnd
  | RotationSet
  | PriorSet
  | PriorImage
  | SceneSet
  | PrecomputeCancel
  | CameraSet
  | ProjectList
  | ProjectSave
  | ProjectOpen
  | HistoryList
  | HistoryKeep
  | HistoryRestore
  | CompositeSet
  | PlatePick
  | PreviewDrop
  | ViewSet
  | ProjectExample;
/**
 * Client's request counter; echoed in replies.
 */
export type Seq = number;
export type Brush = "diffuse" | "specular";
/**
 * @minItems 3
 * @maxItems 3
 */
export type Vec3 = [number, number, number];
/**
 * Where a click places a light (envpaint/lights/placement.py): reflection, its mirror direction (a mirror shows the light's centre at the point); illumination, along the normal; rim, behind the point at a grazing 15 degrees.
 */
export type LightMethod = "reflection" | "illumination" | "rim";
export type LightShape = "rectangle" | "strip" | "disc";
export type LightPreset = "three-point" | "product-strip" | "soft-overhead";
/**
 * Default: the origin.
 *
 * @minItems 3
 * @maxItems 3
 */
export type Vec31 = [number, number, number];
/**
 * Validated per type: one entry in the enum, the allOf and $defs per type.
 */
export type Material = {
  type:
    "lambert" | "ggx" | "phong" | "blinn-phong" | "ward" | "merl" | "preset" | "roughplastic" | "principled" | "gltf";
  [k: string]: unknown;
};
export type ServerMessage =
  | SceneFrame
  | LightingFrame
  | FixedFrame
  | StateMessage
  | Ack
  | ErrorMessage
  | Progress
  | ProjectListing
  | HistoryListing
  | Confirm
  | PlateColour
  | Welcome;
export type PrtObjectMeta = PrtDiffuseObject | PrtGlossyObject;
/**
 * Unit direction, world frame, as shown at the committed rotation.
 *
 * @minItems 3
 * @maxItems 3
 */
export type Vec32 = [number, number, number];

/**
 * First message of a connection. The server answers with welcome, then, if the protocol versions agree, scene, state and lighting; otherwise an error saying to reload the page.
 */
export interface Hello {
  type: "hello";
  seq: Seq;
  /**
   * The page's x-protocol-version (PROTOCOL_VERSION in protocol.gen.ts).
   */
  protocol?: number;
}
export interface StrokeAdd {
  type: "stroke.add";
  seq: Seq;
  stroke: StrokeInput;
}
/**
 * A stroke as painted: world-space surface points, radius in world units at the hit point, linear HDR colour.
 */
export interface StrokeInput {
  brush: Brush;
  color: Vec3;
  /**
   * @minItems 1
   * @maxItems 4096
   */
  points: [Vec3, ...Vec3[]];
  radius: number;
  eye: Vec3;
}
/**
 * A stroke still being painted: solved live but not recorded. A newer preview or any edit supersedes a pending one; stale previews are dropped unsolved.
 */
export interface StrokePreview {
  type: "stroke.preview";
  seq: Seq;
  stroke: StrokeInput;
  /**
   * Id of an existing stroke this preview stands in for (moving a stroke).
   */
  replaces?: string;
}
export interface StrokeUpdate {
  type: "stroke.update";
  seq: Seq;
  id: string;
  changes: StrokeChanges;
}
export interface StrokeChanges {
  brush?: Brush;
  color?: Vec3;
  hidden?: boolean;
  /**
   * Placed on the surface: an orphaned stroke is solved again.
   *
   * @minItems 1
   * @maxItems 4096
   */
  points?: [Vec3, ...Vec3[]];
  radius?: number;
  /**
   * How hard the stroke pulls towards its colour (1: the default).
   */
  strength?: number;
  /**
   * Met wherever the other strokes allow it.
   */
  locked?: boolean;
  name?: string;
}
export interface StrokeRemove {
  type: "stroke.remove";
  seq: Seq;
  id: string;
}
/**
 * Remove every orphaned stroke (left off the surface by a mesh change), as one undo step; an error when there is none.
 */
export interface OrphansRemove {
  type: "orphans.remove";
  seq: Seq;
}
export interface Undo {
  type: "undo";
  seq: Seq;
}
/**
 * Place a light where a click on the model puts it (the light tool, L): the centre from method, point, normal and eye (world, as shown now); the shape's fields as given, the rest their defaults. One undoable change; fixed in the solve (the strokes solve for the rest) and shaded in a 'fixed' frame. The ack's id is the new light's. Bad values are one error line naming the field.
 */
export interface LightAdd {
  type: "light.add";
  seq: Seq;
  method: LightMethod;
  point: Vec3;
  normal: Vec3;
  eye: Vec3;
  shape?: LightShape;
  /**
   * Full angular width, radians (default 30 degrees).
   */
  size?: number;
  /**
   * Height / width (default: the shape's, 0.15 for a strip).
   */
  aspect?: number;
  /**
   * Roll about the centre, radians.
   */
  rotation?: number;
  /**
   * 90->10 % edge width, radians.
   */
  softness?: number;
  colour?: Vec3;
  intensity?: number;
  name?: string;
}
/**
 * Change a light: the fields given (world frame, as shown now, like state.lights), one undoable change. Move it by centre (a unit direction: a drag on the map canvas) or by place (a click or drag on the model, placed as light.add does). A drag sends light.drag as it moves and one light.update on release (each light.update is an undo step and a re-solve). name and hidden alone do not re-solve the strokes.
 */
export interface LightUpdate {
  type: "light.update";
  seq: Seq;
  id: string;
  centre?: Vec3;
  place?: LightPlacement;
  hidden?: boolean;
  /**
   * Match this colour (true): the solve finds the light's colour x intensity per channel with the lobes; false: fixed at what it has now.
   */
  match?: boolean;
  shape?: LightShape;
  /**
   * Full angular width, radians (default 30 degrees).
   */
  size?: number;
  /**
   * Height / width (default: the shape's, 0.15 for a strip).
   */
  aspect?: number;
  /**
   * Roll about the centre, radians.
   */
  rotation?: number;
  /**
   * 90->10 % edge width, radians.
   */
  softness?: number;
  colour?: Vec3;
  intensity?: number;
  name?: string;
}
/**
 * A click on the model: the surface point, its normal and the eye, world frame; the server places the light's centre by method.
 */
export interface LightPlacement {
  method: LightMethod;
  point: Vec3;
  normal: Vec3;
  eye: Vec3;
}
/**
 * A light being dragged (on the map canvas by centre, on the model by place, as light.update takes them): shown at once and recorded nowhere; only the newest pending one is shown. The answer is a lighting frame with preview: true whose coeffs carry the move as lobes, P(light here) - P(light at its committed place) on top of the solved lights, while the 'fixed' frame keeps the committed layer (docs/protocol.md, Placed lights). The release is one light.update (one undo step); preview.drop goes back to the committed lights.
 */
export interface LightDrag {
  type: "light.drag";
  seq: Seq;
  id: string;
  centre?: Vec3;
  place?: LightPlacement;
}
export interface LightRemove {
  type: "light.remove";
  seq: Seq;
  id: string;
}
/**
 * Add a preset's lights, placed relative to the view (from target towards eye, world): three-point (key 45 degrees to the side and above, fill opposite and dimmer, rim behind), product-strip (two tall strips either side and a softbox above), soft-overhead (one big soft disc above). One undoable change; replace: true removes the other lights in the same step. The ack's ids are the new lights'.
 */
export interface LightPresetApply {
  type: "light.preset";
  seq: Seq;
  name: LightPreset;
  eye: Vec3;
  target?: Vec31;
  replace?: boolean;
}
export interface Redo {
  type: "redo";
  seq: Seq;
}
/**
 * Grab the lighting at a surface point (paper section 3.2).
 */
export interface RotateStart {
  type: "rotate.start";
  seq: Seq;
  point: Vec3;
  eye: Vec3;
}
/**
 * The cursor's current surface point. The server iterates towards it in the background and streams lighting frames.
 */
export interface RotateMove {
  type: "rotate.move";
  seq: Seq;
  point: Vec3;
}
/**
 * Release: the rotation reached is committed as one undoable step.
 */
export interface RotateEnd {
  type: "rotate.end";
  seq: Seq;
}
export interface RotationSet {
  type: "rotation.set";
  seq: Seq;
  rotation: Vec3;
}
/**
 * A constant prior environment of this linear colour (a base HDRI is dropped).
 */
export interface PriorSet {
  type: "prior.set";
  seq: Seq;
  color: Vec3;
}
/**
 * Start from this HDRI, kept at full resolution under the lights (a base HDRI, envpaint/base): path inside the project folder (as the upload of kind 'environment' answered), preset its lat-long layout. Undoable; the fixed layer follows in a 'fixed' frame.
 */
export interface PriorImage {
  type: "prior.image";
  seq: Seq;
  path: string;
  preset: "mitsuba" | "threejs" | "blender";
}
/**
 * Change objects, materials, ground or basis. Precompute streams progress, then a new scene frame. Strokes are kept. A long or large precompute is answered by confirm instead, until it is sent again with confirm: true.
 */
export interface SceneSet {
  type: "scene.set";
  seq: Seq;
  scene: SceneSettings;
  /**
   * Go ahead although a confirm message warned of the precompute's time or memory.
   */
  confirm?: boolean;
}
export interface SceneSettings {
  /**
   * @minItems 1
   * @maxItems 64
   */
  objects: [ObjectSettings, ...ObjectSettings[]];
  ground: boolean;
  /**
   * SRBF lights; 2562 solves in seconds, not milliseconds (docs/benchmarks.md).
   */
  basis: 162 | 642 | 2562;
}
/**
 * One scene object. 'mesh' is 'builtin:bunny' or a path inside the project folder (as returned by /api/upload). 'material' is a material object of the project format, checked by its schema (envpaint/schema/project.schema.json).
 */
export interface ObjectSettings {
  name: string;
  mesh: string;
  material: Material;
  /**
   * Optional row-major 4x4 object-to-world matrix (16 numbers), or null for none. Left out in scene.set: an object already in the scene (same name and mesh) keeps its transform, a new mesh is scaled to unit size and stood on the origin.
   */
  transform?:
    | null
    | [
        number,
        number,
        number,
        number,
        number,
        number,
        number,
        number,
        number,
        number,
        number,
        number,
        number,
        number,
        number,
        number
      ];
}
export interface PrecomputeCancel {
  type: "precompute.cancel";
  seq: Seq;
}
/**
 * Remember the view in the project (not an undo step).
 */
export interface CameraSet {
  type: "camera.set";
  seq: Seq;
  eye: Vec3;
  target: Vec3;
  fov_y: number;
}
export interface ProjectList {
  type: "project.list";
  seq: Seq;
}
/**
 * Save as NAME.json in the project folder and continue in it.
 */
export interface ProjectSave {
  type: "project.save";
  seq: Seq;
  name: string;
}
export interface ProjectOpen {
  type: "project.open";
  seq: Seq;
  name: string;
  /**
   * Go ahead although a confirm message warned of the precompute's time or memory.
   */
  confirm?: boolean;
}
/**
 * List the kept versions of the project file (answered by history.listing).
 */
export interface HistoryList {
  type: "history.list";
  seq: Seq;
}
/**
 * Keep the saved design as a version now (Ctrl+S; it is saved after every change anyway). The ack's kept is false when the newest version holds it already.
 */
export interface HistoryKeep {
  type: "history.keep";
  seq: Seq;
}
/**
 * Make a kept version the design again: one undoable change (the camera stays). May precompute (progress, cancellable, confirm) if its scene differs.
 */
export interface HistoryRestore {
  type: "history.restore";
  seq: Seq;
  version: number;
  /**
   * Go ahead although a confirm message warned of the precompute's time or memory.
   */
  confirm?: boolean;
}
/**
 * Set the project's composite settings (the plate and the camera matched to it), or remove them with null. Saved like camera.set and not an undo step; undo and history.restore keep them. The plate is loaded and checked first: a bad one is an error and changes nothing.
 */
export interface CompositeSet {
  type: "composite.set";
  seq: Seq;
  composite: CompositeSettings | null;
}
/**
 * The project file's "composite" object (docs/compositing.md): the background plate and the camera matched to it. plate is the path the upload of kind 'plate' answered, relative to the project folder; tilt and horizon may not both be given.
 */
export interface CompositeSettings {
  /**
   * The background photo (.png, .jpg, .exr, .hdr), relative to the project file's folder.
   */
  plate: string;
  /**
   * Vertical field of view of the photo, degrees; default: camera.fov_y.
   */
  fov_y?: number;
  /**
   * Camera pitch, degrees below the horizontal.
   */
  tilt?: number;
  /**
   * Row of the horizon as a fraction of the plate height from the top (0.5: a level camera); another way to give the pitch.
   */
  horizon?: number;
  /**
   * Camera position; default: camera.eye.
   *
   * @minItems 3
   * @maxItems 3
   */
  eye?: [number, number, number];
  /**
   * Point looked at (its azimuth, and its pitch unless tilt or horizon is given); default: camera.target.
   *
   * @minItems 3
   * @maxItems 3
   */
  target?: [number, number, number];
  /**
   * The ground darkens the photo by the object's shadow; false: the ground is not drawn.
   */
  shadow_catcher?: boolean;
  /**
   * Rays per pixel along each side.
   */
  antialias?: number;
}
/**
 * The eyedropper on the plate: the mean linear RGB of the plate's pixels within radius of (x, y), as envpaint.composite.plate.pick_colour computes it. Answered by plate.colour.
 */
export interface PlatePick {
  type: "plate.pick";
  seq: Seq;
  /**
   * Column in plate pixels; pixel i is centred at i.
   */
  x: number;
  /**
   * Row in plate pixels from the top; pixel j is centred at j.
   */
  y: number;
  /**
   * Pixels.
   */
  radius?: number;
}
/**
 * The stroke being painted was cancelled (Esc): a pending preview is dropped unsolved, and the committed design's lights come back in a lighting frame (preview false) after any preview frame already sent. Answered by ack; not an edit.
 */
export interface PreviewDrop {
  type: "preview.drop";
  seq: Seq;
}
/**
 * Remember the view settings in the project (the fields given; the others stay). Saved like camera.set and not an undo step; undo and history.restore keep them.
 */
export interface ViewSet {
  type: "view.set";
  seq: Seq;
  view: ViewSettings;
}
/**
 * The project file's "view" object (docs/project-format.md): how the designer shows the design. Display only: no solve, export or composite depends on it.
 */
export interface ViewSettings {
  /**
   * Exposure of the view in stops.
   */
  exposure?: number;
  /**
   * What is behind the model.
   */
  backdrop?: "env" | "grey" | "photo";
}
/**
 * Open the bundled showcase example: a fresh copy as example.json in the project folder (an earlier example.json is kept as a version of it), then continue in it, as project.open.
 */
export interface ProjectExample {
  type: "project.example";
  seq: Seq;
  /**
   * Go ahead although a confirm message warned of the precompute's time or memory.
   */
  confirm?: boolean;
}
/**
 * Binary. Geometry and light transfer for the viewport's PRT shader: 'gpu' is its metadata, the arrays are named in envpaint/viewport/payload.py (docs/viewport.md).
 */
export interface SceneFrame {
  type: "scene";
  revision: number;
  scene: SceneSettings;
  gpu: PrtMeta;
  arrays: Arrays;
}
/**
 * The scene frame's PRT metadata (envpaint.viewport.payload.scene_payload).
 */
export interface PrtMeta {
  /**
   * The payload's layout version (payload.VERSION).
   */
  version: 3;
  vertices: number;
  faces: number;
  lights: number;
  sharpness: number;
  /**
   * 2K quadrature directions of the glossy visibility.
   */
  directions: number;
  /**
   * The layout of arrays.diffuse: 4 lights a texel, a vertex's texels consecutive in a row.
   */
  diffuse: {
    texels: number;
    perRow: number;
    width: number;
    height: number;
  };
  diffuseWidth: number;
  blockedWidth: number;
  /**
   * A blocked entry is face << blockedBits | direction.
   */
  blockedBits: number;
  /**
   * Interreflection: a glossy receiver's blocked rays bring the hit's diffuse radiance.
   */
  bounce: boolean;
  /**
   * The precompute's ray origins are p + rayOffset n.
   */
  rayOffset: number;
  objects: PrtObjectMeta[];
  ground: PrtGround | null;
}
export interface PrtDiffuseObject {
  name: string;
  vertexOffset: number;
  vertexCount: number;
  faceOffset: number;
  faceCount: number;
  glossy: false;
  ground: boolean;
}
export interface PrtGlossyObject {
  name: string;
  vertexOffset: number;
  vertexCount: number;
  faceOffset: number;
  faceCount: number;
  glossy: true;
  ground: boolean;
  components: number;
  /**
   * @minItems 1
   * @maxItems 4
   */
  levels: [PrtLevel] | [PrtLevel, PrtLevel] | [PrtLevel, PrtLevel, PrtLevel] | [PrtLevel, PrtLevel, PrtLevel, PrtLevel];
  /**
   * The name of the glossy atlas array.
   */
  glossyArray: string;
  /**
   * @minItems 3
   * @maxItems 3
   */
  glossyShape: [number, number, number];
  brdf: PrtBrdf;
  maxBlocked: number;
}
/**
 * One roughness level's box in the glossy atlas (envpaint.viewport.tables.glossy_atlas).
 */
export interface PrtLevel {
  nO: number;
  nXi: number;
  nPhi: number;
  thetaMax: number;
  z: number;
}
/**
 * The shader's BRDF of a glossy object (envpaint.viewport.brdf.object_brdf): PRT_BRDF id, four parameters per level.
 */
export interface PrtBrdf {
  type: "ggx" | "phong" | "blinnPhong" | "ward" | "roughPlastic" | "principled" | "gltf" | "table" | "tableNearest";
  id: number;
  params: [number, number, number, number][];
  transmittance?: number[];
  array?: string;
  /**
   * @minItems 3
   * @maxItems 3
   */
  bins?: [number, number, number];
}
/**
 * The one flat Lambertian ground that can catch the object's shadow.
 */
export interface PrtGround {
  normal: Vec3;
  object: number;
}
export interface Arrays {
  [k: string]: ArrayInfo;
}
export interface ArrayInfo {
  dtype: "float32" | "uint32" | "int32" | "uint16" | "uint8";
  shape: number[];
  /**
   * Byte offset from the start of the frame; a multiple of 8.
   */
  offset: number;
}
/**
 * Binary. arrays.coeffs: (n, 3) float32 displayed (rotated) light coefficients; arrays.env: (h, w, 3) float32 linear lat-long preview in the Mitsuba layout of the displayed environment (a base HDRI's and the placed lights included, at the lights' rotation). seq is the request it answers (-1 if none).
 */
export interface LightingFrame {
  type: "lighting";
  revision: number;
  seq: number;
  preview: boolean;
  rotation: Vec3;
  solveMs?: number;
  arrays: Arrays;
  /**
   * true: a change's lights as soon as they are solved, before its autosave: coeffs only, no env. The ack follows, then state, then the full frame (same seq and revision) with env. If the save fails, an error and a frame of the committed lights follow instead.
   */
  partial?: boolean;
  /**
   * A refined design's fine lobes (envpaint.viewport.fine.fine_payload; docs/viewport.md, Fine lobes), null without; absent in a partial frame (the page keeps the last). arrays.fineAxes (e, 3) f32, fineCoeffs (e, 3) f32, fineNearest (e,) u32, fineDiffuse (vertices, 3) f32, and per glossy object its fine glossy atlas (glossyArray).
   */
  fine?: null | {
    count: number;
    sharpness: number;
    horizon: number;
    objects: (null | {
      glossyArray: string;
      /**
       * @minItems 3
       * @maxItems 3
       */
      glossyShape: [number, number, number];
      levels: PrtLevel[];
      reachCos: number;
      /**
       * @minItems 4
       * @maxItems 4
       */
      broad: [boolean, boolean, boolean, boolean];
    })[];
  };
}
/**
 * Binary. The fixed layer (a base HDRI and the placed lights not hidden) shaded at rotation (envpaint.viewport.fixed.fixed_payload; docs/viewport.md, The fixed layer), or fixed null with neither. Sent after the scene frame it belongs to (a scene frame drops the page's fixed layer) and whenever it changes; the page shows it while the lighting frame's rotation is this one (hidden during a rotate drag).
 */
export interface FixedFrame {
  type: "fixed";
  revision: number;
  rotation: Vec3;
  fixed: PrtFixed | null;
  arrays: Arrays;
}
export interface PrtFixed {
  version: 4;
  vertices: number;
  albedoBins: number;
  objects: (PrtFixedObject | null)[];
  /**
   * The catching ground's fixed diffuse radiance with nothing above it.
   */
  groundWithout: Vec3 | null;
  peaks: PrtFixedPeaks | null;
}
/**
 * A glossy object's fixed glossy part: its distinct blurred maps (width x height each, stacked) and per glossy component the map it reads (-1: broad, shaded by fixedIrradiance), seen through the open share of f_c cos fixedDirectionPower; sampled[c]: component c adds colour_c sum_s (1 - blocked) f_c(d_s, w_o) cos power_s over the peaks (its map then lacks them), f_c of roughness level `level` (the scene frame's brdf.params index).
 */
export interface PrtFixedObject {
  glossyArray: string;
  albedoArray: string;
  width: number;
  height: number;
  level: number;
  /**
   * @minItems 1
   * @maxItems 4
   */
  sampled: [boolean] | [boolean, boolean] | [boolean, boolean, boolean] | [boolean, boolean, boolean, boolean];
  /**
   * @minItems 1
   * @maxItems 4
   */
  components:
    | [
        {
          map: number;
        }
      ]
    | [
        {
          map: number;
        },
        {
          map: number;
        }
      ]
    | [
        {
          map: number;
        },
        {
          map: number;
        },
        {
          map: number;
        }
      ]
    | [
        {
          map: number;
        },
        {
          map: number;
        },
        {
          map: number;
        },
        {
          map: number;
        }
      ];
  /**
   * Filtered importance sampling (base/fis.py) of the components flagged in `components`: their map is the first of `levels` maps (B blurred by 2 pi / width 2^(l - 1), level 0 unblurred) read by `samples` GGX visible-normal samples of roughness `alpha`, each at the level of its footprint (times `footprint`); null: every narrow component reads its map at the mirror direction.
   */
  filtered?: null | {
    alpha: number;
    samples: number;
    levels: number;
    footprint: number;
    /**
     * @minItems 1
     * @maxItems 4
     */
    components: [boolean] | [boolean, boolean] | [boolean, boolean, boolean] | [boolean, boolean, boolean, boolean];
  };
}
/**
 * The fixed layer's light-sampled peaks (null: none): directionsArray (2, count, 4) float32, row 0 the world directions, row 1 their power (RGB, radiance x solid angle); blockedArray (vertices, words) uint32, bit s % 32 of word s // 32 set where the vertex's ray towards peak s is blocked.
 */
export interface PrtFixedPeaks {
  count: number;
  words: number;
  directionsArray: string;
  blockedArray: string;
}
/**
 * The whole design but its arrays. Sent after every change, to every connected client.
 */
export interface StateMessage {
  type: "state";
  revision: number;
  strokes: StrokeState[];
  /**
   * The placed lights, in the order added (a preset's in its order).
   */
  lights: LightState[];
  canUndo: boolean;
  canRedo: boolean;
  rotation: Vec3;
  prior: Vec3;
  /**
   * The base HDRI the design starts from (prior.image), or null for a constant prior (prior is then its colour; with an image, its mean).
   */
  priorImage?: null | {
    path: string;
    preset: "mitsuba" | "threejs" | "blender";
  };
  scene: SceneSettings;
  project: {
    name: string;
    folder: string;
  };
  camera: {
    eye: Vec3;
    target: Vec3;
    fov_y: number;
  };
  composite: CompositeState | null;
  /**
   * The project's saved view settings, or null when it has none (the page chooses the view: docs/viewport.md).
   */
  view: ViewSettings | null;
}
export interface StrokeState {
  id: string;
  brush: Brush;
  color: Vec3;
  points: Vec3[];
  radius: number;
  eye: Vec3;
  rotation: Vec3;
  hidden: boolean;
  /**
   * The stroke's own name, or 'Stroke N' from its id.
   */
  name: string;
  strength: number;
  locked: boolean;
  /**
   * Left off the surface by a mesh change: not solved until moved onto it (or removed).
   */
  orphaned: boolean;
  attainment: StrokeAttainment;
}
/**
 * How well the committed lights meet the stroke (envpaint/attainment.py): achieved is the mean rendered colour over its vertices at its paint-time view; miss is |achieved - target| / max(|target|, 0.02); for a missed stroke, the strokes pulling it off (null: the prior), the physical limits and advice.
 */
export interface StrokeAttainment {
  status: "met" | "missed" | "hidden" | "orphaned" | "empty";
  achieved: Vec3 | null;
  miss: number | null;
  conflicts: {
    stroke: string | null;
    push: number;
  }[];
  limits: {
    kind: string;
    text: string;
    other: string | null;
  }[];
  advice: string[];
}
/**
 * A placed light as it shows now (envpaint/lights/shapes.py): world frame (+Y up) at the committed rotation; angles in radians. size is the full angular width, aspect height/width, rotation the roll about its centre (0: width along the horizon, positive counter-clockwise on the map canvas), softness the 90->10 % edge width; colour x intensity is its radiance.
 */
export interface LightState {
  id: string;
  /**
   * The light's own name, or 'Light N' from its id.
   */
  name: string;
  hidden: boolean;
  /**
   * Match this colour: the solve finds colour x intensity (as the strokes ask), and these are the solved values; false: fixed, the strokes solve for the rest.
   */
  match: boolean;
  shape: LightShape;
  centre: Vec32;
  size: number;
  aspect: number;
  rotation: number;
  softness: number;
  colour: Vec3;
  intensity: number;
}
/**
 * The composite as the engine renders it: the plate's size (GET /api/plate serves it for display) and the camera matched to it (envpaint.composite.render.plate_camera), which the viewport uses while the plate is shown.
 */
export interface CompositeState {
  settings: CompositeSettings;
  width: number;
  height: number;
  camera: {
    eye: Vec3;
    target: Vec3;
    fov_y: number;
  };
  /**
   * settings.shadow_catcher, and the scene has a ground to catch the shadow.
   */
  shadowCatcher: boolean;
}
/**
 * The request seq was applied and persisted (autosaved) as revision.
 */
export interface Ack {
  type: "ack";
  seq: number;
  revision: number;
  id?: string;
  /**
   * history.keep: a version was added.
   */
  kept?: boolean;
  /**
   * light.preset: the new lights' ids.
   */
  ids?: string[];
}
/**
 * A request failed; nothing changed. message is one line for the user.
 */
export interface ErrorMessage {
  type: "error";
  seq?: number;
  message: string;
  file?: string;
}
export interface Progress {
  type: "progress";
  stage: string;
  fraction: number;
  done?: boolean;
}
export interface ProjectListing {
  type: "project.listing";
  seq: number;
  projects: string[];
}
/**
 * The kept versions, newest first; notes name files of the history folder that were skipped.
 */
export interface HistoryListing {
  type: "history.listing";
  seq: number;
  versions: VersionInfo[];
  notes: string[];
}
/**
 * A kept version: number grows with every version; time (ISO 8601, UTC) is when that content was saved; size in bytes.
 */
export interface VersionInfo {
  number: number;
  time: string;
  strokes: number;
  size: number;
}
/**
 * The request seq (scene.set, project.open, history.restore) would precompute for long or use most of the free memory: nothing changed; send it again with confirm: true to go ahead.
 */
export interface Confirm {
  type: "confirm";
  seq: number;
  request: string;
  message: string;
  estimate: Estimate;
}
/**
 * A precompute's cost: seconds from the measured ray rate, bytes of peak memory (D is vertices x lights x 4 bytes, plus the rest), against the memory the machine has free. verdict: ok, confirm (ask the user first) or refuse (does not fit).
 */
export interface Estimate {
  vertices: number;
  faces: number;
  lights: number;
  samples: number;
  seconds: number;
  bytes: number;
  available: number;
  cached: boolean;
  verdict: "ok" | "confirm" | "refuse";
}
/**
 * The answer to plate.pick: linear RGB.
 */
export interface PlateColour {
  type: "plate.colour";
  seq: number;
  color: Vec3;
}
/**
 * The first answer to hello: the server's x-protocol-version. A page that speaks another one must be reloaded.
 */
export interface Welcome {
  type: "welcome";
  seq: number;
  protocol: number;
}

/** The protocol version (x-protocol-version) that hello and welcome carry. */
export const PROTOCOL_VERSION = 3;

/** Requests that may precompute (x-precomputes): the server may answer them with confirm. */
export const PRECOMPUTING: readonly string[] = ["scene.set","project.open","history.restore","project.example"];

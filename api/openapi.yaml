openapi: 3.0.3
info:
  title: Cranio REST API
  version: "1"
  description: |
    craniod's API. Everything is JSON unless stated. Authenticate with
    `Authorization: Bearer <token>` (WebSocket: `?access_token=`). Roles are ordered
    viewer < planner < operator < admin. Every 4xx/5xx response has the Error shape.
    A test (tests/unit/openapi_test.cc) checks that every route craniod serves is listed here
    and that nothing listed here is missing from craniod.

    Limits (docs/security.md): the route, the token and the declared Content-Length are judged
    on the header, before any body byte is read (401/403/404/405/413 then). Upload routes
    (POST /models, POST /blobs) take up to max_body_bytes (256 MiB), every other route up to
    max_json_body_bytes (8 MiB). JSON bodies nest at most 64 deep and hold only finite numbers
    (400 invalid_json with details.pointer). Every connection may be answered 503 busy (with
    Retry-After) when the in-flight body budget or the connection cap is reached, 408
    body_too_slow when a body arrives slower than the minimum rate.
servers:
  - url: http://127.0.0.1:8080
security:
  - bearer: []
paths:
  /api/v1/system:
    get:
      summary: Server identity, integer API version, uptime and plugin counts
      security: []
      responses:
        "200":
          description: OK
          content:
            application/json:
              schema: { $ref: "#/components/schemas/System" }
  /api/v1/health:
    get:
      summary: Liveness of the database and blob store
      security: []
      responses:
        "200": { description: All checks pass, content: { application/json: { schema: { $ref: "#/components/schemas/Health" } } } }
        "503": { description: A check fails, content: { application/json: { schema: { $ref: "#/components/schemas/Health" } } } }
  /api/v1/me:
    get:
      summary: The calling token (role viewer)
      responses:
        "200": { description: OK, content: { application/json: { schema: { $ref: "#/components/schemas/Token" } } } }
        "401": { $ref: "#/components/responses/Unauthorized" }
  /api/v1/plugins:
    get:
      summary: Loaded plugins, and refused ones with code and reason (role viewer)
      parameters:
        - { name: kind, in: query, required: false, schema: { type: string, enum: [planner, perception, executor, hardware] } }
      responses:
        "200": { description: OK, content: { application/json: { schema: { $ref: "#/components/schemas/Plugins" } } } }
        "400": { $ref: "#/components/responses/BadRequest" }
        "401": { $ref: "#/components/responses/Unauthorized" }
  /api/v1/tokens:
    get:
      summary: All tokens, without secrets (role admin)
      responses:
        "200":
          description: OK
          content:
            application/json:
              schema:
                type: object
                properties:
                  items: { type: array, items: { $ref: "#/components/schemas/Token" } }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "403": { $ref: "#/components/responses/Forbidden" }
    post:
      summary: Create a token; the secret is in the response only (role admin)
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              required: [name, role]
              properties:
                name: { type: string, minLength: 1, maxLength: 100 }
                role: { type: string, enum: [viewer, planner, operator, admin] }
      responses:
        "201":
          description: Created
          content:
            application/json:
              schema:
                allOf:
                  - $ref: "#/components/schemas/Token"
                  - type: object
                    properties:
                      token: { type: string, description: "the secret, shown only here" }
        "400": { $ref: "#/components/responses/BadRequest" }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "403": { $ref: "#/components/responses/Forbidden" }
        "413": { $ref: "#/components/responses/TooLarge" }
        "415": { $ref: "#/components/responses/UnsupportedMediaType" }
        "422": { $ref: "#/components/responses/Invalid" }
  /api/v1/tokens/{id}:
    delete:
      summary: Revoke a token (role admin); the last active admin cannot be revoked
      parameters:
        - { name: id, in: path, required: true, schema: { type: integer, minimum: 1 } }
      responses:
        "200": { description: Revoked, content: { application/json: { schema: { $ref: "#/components/schemas/Token" } } } }
        "400": { $ref: "#/components/responses/BadRequest" }
        "404": { $ref: "#/components/responses/NotFound" }
        "409": { description: "already_revoked or last_admin", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
  /api/v1/audit:
    get:
      summary: Audit trail, newest first (role admin)
      parameters:
        - { name: limit, in: query, required: false, schema: { type: integer, minimum: 1, maximum: 1000, default: 100 } }
        - { name: before, in: query, required: false, description: "only entries with id < before", schema: { type: integer, minimum: 1 } }
      responses:
        "200":
          description: OK
          content:
            application/json:
              schema:
                type: object
                properties:
                  items: { type: array, items: { $ref: "#/components/schemas/AuditEntry" } }
        "400": { $ref: "#/components/responses/BadRequest" }
        "403": { $ref: "#/components/responses/Forbidden" }
  /api/v1/blobs:
    get:
      summary: Stored blobs, newest first (role viewer)
      responses:
        "200":
          description: OK
          content:
            application/json:
              schema:
                type: object
                properties:
                  items: { type: array, items: { $ref: "#/components/schemas/Blob" } }
    post:
      summary: Store the request body as a blob named by its SHA-256 (role planner)
      description: 201 when new, 200 when identical content was already stored. Any content type.
      requestBody:
        required: true
        content:
          application/octet-stream:
            schema: { type: string, format: binary }
      responses:
        "200": { description: Already stored, content: { application/json: { schema: { $ref: "#/components/schemas/Blob" } } } }
        "201": { description: Stored, content: { application/json: { schema: { $ref: "#/components/schemas/Blob" } } } }
        "403": { $ref: "#/components/responses/Forbidden" }
        "413": { $ref: "#/components/responses/TooLarge" }
        "422": { $ref: "#/components/responses/Invalid" }
  /api/v1/blobs/{hash}:
    get:
      summary: A blob's bytes, with the media type it was stored with (role planner: a DICOM upload holds PHI)
      parameters:
        - { name: hash, in: path, required: true, schema: { type: string, pattern: "^[0-9a-f]{64}$" } }
      responses:
        "200": { description: The bytes, content: { application/octet-stream: { schema: { type: string, format: binary } } } }
        "400": { $ref: "#/components/responses/BadRequest" }
        "404": { $ref: "#/components/responses/NotFound" }
  /api/v1/events:
    get:
      summary: "WebSocket (role viewer): a hello message, then one message per audit entry"
      description: |
        Upgrade with the usual WebSocket headers. Messages are JSON text frames:
        `{"type":"hello","server":"craniod","version":…,"api_version":1,"actor":…,"audit":bool}`
        first. Admin tokens (the role GET /audit needs; `audit` true) then get
        `{"type":"audit","entry":AuditEntry}` per entry; every other role gets
        `{"type":"change","action":…,"target":…,"at":…}` per successful change, without actor
        or details. Revoking the token closes the socket (close code 1008).
        Send `{"type":"ping"}` to get `{"type":"pong"}`.
        A slow client loses the oldest queued messages (512 per client), never blocks the server.
      parameters:
        - { name: access_token, in: query, required: false, schema: { type: string } }
      responses:
        "101": { description: Switching protocols }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "404": { $ref: "#/components/responses/NotFound" }
  /api/v1/models:
    get:
      summary: Stored skull models, newest first (role viewer)
      responses:
        "200": { description: OK, content: { application/json: { schema: { type: object, properties: { items: { type: array, items: { $ref: "#/components/schemas/Model" } } } } } } }
    post:
      summary: Upload a skull model; the body is the file itself (role planner)
      description: |
        Meshes: STL (binary or ASCII), OBJ, PLY. CT: MetaImage .mha, NIfTI .nii/.nii.gz, or a
        .zip of a DICOM series (or of an .mhd with its data file); the bone surface is extracted
        with flying edges at iso_hu, in the patient frame (DICOM LPS, mm: a series' orientation
        and a MetaImage's TransformMatrix honoured). A DICOM zip is refused with 422 and a code:
        several_series (details.series lists them; choose with series_uid), unknown_series,
        gantry_tilt, inconsistent_series, unsupported_dicom, not_dicom. The format comes from `name`, else Content-Disposition's
        filename, else the media type, else the first bytes. Identical bytes with identical
        options return the existing model (200).
      parameters:
        - { name: name, in: query, required: false, description: "file name, e.g. skull.stl", schema: { type: string } }
        - { name: unit, in: query, required: false, description: "mesh unit; needed when the size makes no sense in mm", schema: { type: string, enum: [mm, cm, m, in] } }
        - { name: iso_hu, in: query, required: false, description: "CT bone threshold", schema: { type: number, default: 300 } }
        - { name: series_uid, in: query, required: false, description: "which DICOM series of a .zip holding several (422 several_series lists them); digits and dots, ≤ 64", schema: { type: string, pattern: "^[0-9.]{1,64}$" } }
      requestBody:
        required: true
        content:
          application/octet-stream: { schema: { type: string, format: binary } }
      responses:
        "200": { description: Already stored, content: { application/json: { schema: { $ref: "#/components/schemas/Model" } } } }
        "201": { description: Imported, content: { application/json: { schema: { $ref: "#/components/schemas/Model" } } } }
        "400": { $ref: "#/components/responses/BadRequest" }
        "403": { $ref: "#/components/responses/Forbidden" }
        "413": { $ref: "#/components/responses/TooLarge" }
        "422": { description: "unsupported_format, parse_failed, unknown_unit, bad_unit, no_surface, a DICOM series' own (several_series, unknown_series, gantry_tilt, inconsistent_series, unsupported_dicom, not_dicom), or too_large (a .zip over its budget of entries, inflated bytes or ratio; a CT header declaring more than 512³ voxels); details.supported lists the formats", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
  /api/v1/models/{id}:
    get:
      summary: One model with its mesh statistics (role viewer)
      parameters:
        - { name: id, in: path, required: true, schema: { type: integer, minimum: 1 } }
      responses:
        "200": { description: OK, content: { application/json: { schema: { $ref: "#/components/schemas/Model" } } } }
        "404": { $ref: "#/components/responses/NotFound" }
  /api/v1/models/{id}/mesh:
    get:
      summary: The model's surface as binary STL in mm (for the UI) (role viewer)
      parameters:
        - { name: id, in: path, required: true, schema: { type: integer, minimum: 1 } }
      responses:
        "200": { description: Binary STL, content: { model/stl: { schema: { type: string, format: binary } } } }
        "404": { $ref: "#/components/responses/NotFound" }
  /api/v1/models/{id}/thickness:
    get:
      summary: "The bone thickness at each corner of each triangle of the model's STL, for a colour map (role viewer)"
      description: >
        Little-endian float32, 3 per triangle in the order of GET /api/v1/models/{id}/mesh, in mm:
        along the vertex normal, either way, the distance to the nearest other crossing of the
        mesh within 20 mm; NaN where there is none (a mesh with one surface, an open edge).
        Computed on first request (seconds for a CT's mesh) and kept in memory.
      parameters:
        - { name: id, in: path, required: true, schema: { type: integer, minimum: 1 } }
      responses:
        "200": { description: float32 values, content: { application/octet-stream: { schema: { type: string, format: binary } } } }
        "404": { $ref: "#/components/responses/NotFound" }
  /api/v1/models/{id}/slice:
    get:
      summary: "One CT slice for the surgeon's views: 8-bit pixels and where they are in the model frame (role viewer)"
      description: >
        Along the volume's own voxel axes: axial (k fixed), coronal (j), sagittal (i), in the
        radiological convention (patient left to the right, anterior/superior up). Pixel (c, r)
        is at corner_mm + c·u_mm + r·v_mm in the model frame (LPS, mm). Thinned to max_px by
        taking every stride-th voxel; lo_hu → 0 and hi_hu → 255.
      parameters:
        - { name: id, in: path, required: true, schema: { type: integer, minimum: 1 } }
        - { name: axis, in: query, schema: { type: string, enum: [axial, coronal, sagittal], default: axial } }
        - { name: index, in: query, description: "slice index, default the middle", schema: { type: integer, minimum: 0 } }
        - { name: max_px, in: query, schema: { type: integer, minimum: 16, maximum: 1024, default: 256 } }
        - { name: lo_hu, in: query, schema: { type: integer, default: -200 } }
        - { name: hi_hu, in: query, schema: { type: integer, default: 1600 } }
      responses:
        "200":
          description: The slice
          content:
            application/json:
              schema:
                type: object
                required: [model_id, axis, index, count, width, height, corner_mm, u_mm, v_mm, pixels]
                properties:
                  model_id: { type: integer }
                  axis: { type: string }
                  index: { type: integer }
                  count: { type: integer, description: slices along this axis }
                  width: { type: integer }
                  height: { type: integer }
                  stride: { type: integer }
                  window_hu: { type: array, items: { type: integer } }
                  corner_mm: { type: array, items: { type: number } }
                  u_mm: { type: array, items: { type: number } }
                  v_mm: { type: array, items: { type: number } }
                  pixels: { type: string, format: byte, description: "width × height bytes, row by row, base64" }
        "404": { $ref: "#/components/responses/NotFound" }
        "409": { description: "not_a_ct (a mesh model), model_frame_outdated, model_unreadable", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
        "422": { description: "validation_failed: details.parameter names axis, index, max_px, lo_hu or hi_hu", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
  /api/v1/plans:
    get:
      summary: Plans, newest first, with their summaries (role viewer)
      responses:
        "200": { description: OK, content: { application/json: { schema: { type: object, properties: { items: { type: array, items: { $ref: "#/components/schemas/PlanMeta" } } } } } } }
    post:
      summary: Plan a window on a model with the dual-contour adaptive spiral (role planner)
      requestBody:
        required: true
        content:
          application/json: { schema: { $ref: "#/components/schemas/PlanRequest" } }
      responses:
        "201": { description: Planned, content: { application/json: { schema: { $ref: "#/components/schemas/PlanMeta" } } } }
        "400": { $ref: "#/components/responses/BadRequest" }
        "403": { $ref: "#/components/responses/Forbidden" }
        "415": { $ref: "#/components/responses/UnsupportedMediaType" }
        "422": { description: "invalid_parameter (details.field), degenerate_axis, no_surface_near_center, cylinder_outside_skull / no_inner_surface / implausible_thickness / contour_discontinuous (details.phi_ranges in degrees), validation_failed (model_id, planner)", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
        "503": { description: "no_planner: no planner plugin is loaded", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
  /api/v1/plans/{id}:
    get:
      summary: A plan with its full result (frame, contours, thickness, T_main, T_aux) (role viewer)
      parameters:
        - { name: id, in: path, required: true, schema: { type: integer, minimum: 1 } }
      responses:
        "200": { description: OK, content: { application/json: { schema: { allOf: [ { $ref: "#/components/schemas/PlanMeta" }, { type: object, properties: { result: { $ref: "#/components/schemas/PlanResult" } } } ] } } } }
        "404": { $ref: "#/components/responses/NotFound" }
  /api/v1/plans/{id}/trajectory:
    get:
      summary: One trajectory (tool-tip waypoints, model frame) as JSON or CSV (role viewer)
      parameters:
        - { name: id, in: path, required: true, schema: { type: integer, minimum: 1 } }
        - { name: which, in: query, required: false, schema: { type: string, enum: [main, aux], default: main } }
        - { name: format, in: query, required: false, schema: { type: string, enum: [json, csv], default: json } }
      responses:
        "200":
          description: "Columns x_mm, y_mm, z_mm, qw, qx, qy, qz, phi_rad, alpha, turn, xi, clearance_mm (the ball-clearance raise, mm)"
          content:
            application/json: { schema: { $ref: "#/components/schemas/Table" } }
            text/csv: { schema: { type: string } }
        "400": { $ref: "#/components/responses/BadRequest" }
        "404": { $ref: "#/components/responses/NotFound" }
  /api/v1/registrations:
    get:
      summary: The newest 100 registrations (role viewer)
      responses:
        "200": { description: OK, content: { application/json: { schema: { type: object, properties: { items: { type: array, items: { $ref: "#/components/schemas/Registration" } } } } } } }
    post:
      summary: Register a depth-camera cloud (a stored blob, PCD or PLY) to a model (role operator)
      description: >
        Coarse stage from initial_T_camera_model, else from ≥ 3 landmark pairs (Umeyama), else
        a global rotation search (options.global_method; FPFH + RANSAC on request); fine stage (options.fine_method) the robust
        coarse-to-fine point-to-plane ICP on the model's cached surface (the default), or PCL's
        point-to-plane ICP or GICP. T_base_model = T_base_camera · T_camera_model. A result with
        fitness < 0.9, a degenerate pose (a direction the surface does not constrain) or an
        estimated TRE > 2 mm is stored with acceptable=false and warnings, and sessions refuse
        it. A dome alone (a bare vault, the ellipsoid phantom seen from above) can slide along
        itself: the TRE's basin probes flag it; give a view with the face or forehead, or
        landmarks. The model's surface is built on its first registration (about a second for
        a head) and cached. Coordinates beyond 100 m are refused.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [model_id, cloud_hash, unit]
              properties:
                model_id: { type: integer }
                cloud_hash: { type: string, description: "SHA-256 of the cloud uploaded with POST /api/v1/blobs" }
                unit: { type: string, enum: [m, mm], description: "what the cloud's coordinates are in" }
                T_base_camera: { $ref: "#/components/schemas/Transform" }
                initial_T_camera_model: { $ref: "#/components/schemas/Transform" }
                landmarks: { type: array, minItems: 3, items: { type: object, required: [camera_mm, model_mm], properties: { camera_mm: { $ref: "#/components/schemas/Vec3" }, model_mm: { $ref: "#/components/schemas/Vec3" } } } }
                plan_id: { type: integer, description: "the TRE is estimated at this plan's window centre" }
                options:
                  type: object
                  properties:
                    coarse_voxel_mm: { type: number, default: 3 }
                    fine_voxel_mm: { type: number, description: "robust: the dense stages' grid, (0, 6], default 2.5; PCL: its grid, default 2" }
                    inlier_mm: { type: number, default: 2 }
                    normal_radius_mm: { type: number, default: 4, description: "(0, 20]" }
                    feature_radius_mm: { type: number, default: 15, description: "(0, 50]" }
                    icp_iterations: { type: integer, description: "robust: per stage, 1..200, default 25; PCL: per pass, default 60" }
                    global_method: { type: string, enum: [rotation_search, fpfh], default: rotation_search, description: "the coarse stage when neither initial_T_camera_model nor landmarks is given (robust fine stage only; the PCL fine stages use fpfh)" }
                    fine_method: { type: string, enum: [robust, point_to_plane, gicp], default: robust, description: "robust: coarse-to-fine point-to-plane ICP with a Geman-McClure kernel on the model's cached surface (docs/registration.md); point_to_plane / gicp: PCL's, on the same cached samples" }
      responses:
        "201": { description: Stored, content: { application/json: { schema: { $ref: "#/components/schemas/Registration" } } } }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "403": { $ref: "#/components/responses/Forbidden" }
        "422": { description: "validation_failed (details.field), bad_cloud, registration_failed", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
  /api/v1/registrations/{id}:
    get:
      summary: One registration (role viewer)
      parameters:
        - { name: id, in: path, required: true, schema: { type: integer, minimum: 1 } }
      responses:
        "200": { description: OK, content: { application/json: { schema: { $ref: "#/components/schemas/Registration" } } } }
        "404": { $ref: "#/components/responses/NotFound" }
  /api/v1/hand-eye:
    post:
      summary: Hand-eye calibration from robot/camera pose pairs (OpenCV calibrateHandEye; role operator)
      description: >
        Park by default, cross-checked by a second method (Tsai by default); agree is false when
        they differ by more than 0.5° or 2 mm. eye_in_hand returns T_flange_camera, eye_to_hand
        (a fixed camera) returns T_base_camera. Not stored; the result goes into registrations.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [pairs]
              properties:
                mode: { type: string, enum: [eye_in_hand, eye_to_hand], default: eye_to_hand }
                method: { type: string, enum: [tsai, park, horaud, andreff, daniilidis], default: park }
                check_method: { type: string, enum: [tsai, park, horaud, andreff, daniilidis], default: tsai }
                pairs: { type: array, minItems: 3, items: { type: object, required: [T_base_flange, T_camera_target], properties: { T_base_flange: { $ref: "#/components/schemas/Transform" }, T_camera_target: { $ref: "#/components/schemas/Transform" } } } }
      responses:
        "200": { description: "T_flange_camera or T_base_camera, check {method, rotation_deg, translation_mm}, agree, residual", content: { application/json: { schema: { type: object } } } }
        "422": { $ref: "#/components/responses/Invalid" }
  /api/v1/sessions:
    get:
      summary: Sessions, newest first (role viewer)
      parameters:
        - { name: limit, in: query, required: false, schema: { type: integer, minimum: 1, maximum: 500, default: 50 } }
        - { name: before, in: query, required: false, schema: { type: integer } }
      responses:
        "200": { description: OK, content: { application/json: { schema: { type: object, properties: { items: { type: array, items: { $ref: "#/components/schemas/Session" } } } } } } }
    post:
      summary: Create a session and arm the cell (role operator)
      description: >
        Validates everything, stores the session, instantiates the hardware, perception and
        executor plugins, starts the hardware and loads the plan (state armed). One live session
        per server (one robot): 409 session_live. A session that ended in a fault blocks new ones
        until acknowledged: 409 unacknowledged_fault. Without registration_id or T_base_model, the
        sim hardware uses its own true model pose (a perfect registration; a warning says so).
        The sim's window follows the plan (centre, axis, radius) and it mills the planned
        model's own bone (CT volume, two-surface mesh or the phantom; truth.truth_source names
        it). Conveniences that bypass a check (accept_poor_registration, a typed T_base_model,
        the sim's true pose) are allowed with the sim hardware, or on real hardware to an admin
        only; each is listed in the reply's overrides and audited as session.override.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [plan_id]
              properties:
                plan_id: { type: integer }
                registration_id: { type: integer }
                accept_poor_registration: { type: boolean, default: false }
                T_base_model: { $ref: "#/components/schemas/Transform" }
                hardware: { type: string, default: sim }
                hardware_config: { type: object, description: "merged over what the plan implies (see docs/simulator.md for sim keys)" }
                perception: { type: string, nullable: true, default: cma, description: "null or none: no perception (open_loop only)" }
                perception_config: { type: object }
                executor: { type: string, enum: [projection, stop, open_loop], default: projection }
                v_set_mm_s: { type: number }
                v_safe_mm_s: { type: number }
                xi_safe: { type: number }
                executor_params: { type: object, description: "accel_mm_s2, retract_mm, retract_mm_s, extra_depth_mm (default 2.5), extra_step_mm, approach_mm_s, max_turn_deg_s, gate_contact_s, gate_xi, sensed_completion (0|1, default 0), completion_step_mm, completion_fraction, completion_depth_mm (default 0.35), through_threshold, max_passes, ring_completion (0|1, default 1), ring_excess (0.6), ring_fraction (0.9), ring_depth_mm (1.5), gate_ring_s (2), gate_ring_xi (0.9), gate_ring_loud (0|1, default 1: the gate's ring must have been loud, not only heard), hold_while_ring (0|1, default 0), ring_trust_clearance_mm (0.15: arcs of T_mod whose planned ball clearance is larger follow the ring only to completion_depth_mm), ring_estimate (0|1, default 1: arcs step half the bone the ring's level says is left), ring_gain_at_0 (50) and ring_decay_mm (0.8) (the spindle's ring calibration), ring_max_step_mm (0.5), ring_side_through_mm (0.1), groove_floor (0|1, default 1: T_mod follows the groove T_main already cut — down where that is deeper, up where it would cut past the bone the ring heard under it) (docs/execution.md)" }
                limits:
                  type: object
                  properties:
                    max_force_n: { type: number, default: 60 }
                    max_target_speed_mm_s: { type: number, default: 20 }
                    stale_cycles: { type: integer, default: 3 }
                    depth_margin_mm: { type: number, default: 0.5, description: "depth floor = deepest planned point − extra_depth_mm − this, along n; it follows δ after breakthrough" }
                    max_delta_mm: { type: number, default: 3 }
                    plugin_budget_ms: { type: number, minimum: 5, maximum: 5000, description: "one plugin call longer than this faults the session. Default on real hardware 50 ms of wall time; on a simulator 1000 ms of the control thread's CPU time (10 s of wall time for a call that blocks). Given explicitly it is wall time on either" }
                realtime: { type: boolean, default: true, description: "false: cycles back to back (simulation only)" }
                speed: { type: number, default: 1, minimum: 0.1, maximum: 50, description: "cycles per 10 ms (simulation only)" }
      responses:
        "201": { description: "Armed; warnings lists what the server assumed", content: { application/json: { schema: { $ref: "#/components/schemas/Session" } } } }
        "403": { $ref: "#/components/responses/Forbidden" }
        "409": { description: "session_live, session_arming (another create is arming), robot_lease_lost (another craniod took this robot id in a shared store), unacknowledged_fault, estopped (an e-stop came while arming), plan_corrupt (the plan's stored trajectory fails its hash), model_frame_outdated (a DICOM or NIfTI model imported before CT volumes were read in the patient frame: upload it again)", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
        "422": { description: "validation_failed (details.field: also hardware when the plugin cannot work on the model, hardware_config for a refused key), arming_failed (details.session_id)", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
        "503": { description: "robot_description_missing (no cell URDF), busy (workers saturated; Retry-After)", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
  /api/v1/sessions/{id}:
    get:
      summary: One session with its state, reason, truth (simulation) and loop statistics (role viewer)
      parameters:
        - { name: id, in: path, required: true, schema: { type: integer, minimum: 1 } }
      responses:
        "200": { description: OK, content: { application/json: { schema: { $ref: "#/components/schemas/Session" } } } }
        "404": { $ref: "#/components/responses/NotFound" }
  /api/v1/sessions/{id}/start:
    post:
      summary: Start an armed session's control loop (role operator)
      parameters:
        - { name: id, in: path, required: true, schema: { type: integer, minimum: 1 } }
      responses:
        "200": { description: The session, content: { application/json: { schema: { $ref: "#/components/schemas/Session" } } } }
        "404": { $ref: "#/components/responses/NotFound" }
        "409": { description: "invalid_state: not possible in the session's state", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
  /api/v1/sessions/{id}/pause:
    post:
      summary: "Pause: the tool holds, the executor does not advance (role operator)"
      parameters:
        - { name: id, in: path, required: true, schema: { type: integer, minimum: 1 } }
      responses:
        "200": { description: The session, content: { application/json: { schema: { $ref: "#/components/schemas/Session" } } } }
        "404": { $ref: "#/components/responses/NotFound" }
        "409": { description: "invalid_state: not possible in the session's state", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
  /api/v1/sessions/{id}/resume:
    post:
      summary: Resume a paused session (role operator)
      parameters:
        - { name: id, in: path, required: true, schema: { type: integer, minimum: 1 } }
      responses:
        "200": { description: The session, content: { application/json: { schema: { $ref: "#/components/schemas/Session" } } } }
        "404": { $ref: "#/components/responses/NotFound" }
        "409": { description: "invalid_state: not possible in the session's state", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
  /api/v1/sessions/{id}/abort:
    post:
      summary: "Abort: safe stop, then the session ends aborted (role operator)"
      parameters:
        - { name: id, in: path, required: true, schema: { type: integer, minimum: 1 } }
      responses:
        "200": { description: The session, content: { application/json: { schema: { $ref: "#/components/schemas/Session" } } } }
        "404": { $ref: "#/components/responses/NotFound" }
        "409": { description: "invalid_state: not possible in the session's state", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
  /api/v1/sessions/{id}/acknowledge:
    post:
      summary: Acknowledge a fault (fault → aborted); frees the cell (role operator)
      parameters:
        - { name: id, in: path, required: true, schema: { type: integer, minimum: 1 } }
      responses:
        "200": { description: The session, content: { application/json: { schema: { $ref: "#/components/schemas/Session" } } } }
        "404": { $ref: "#/components/responses/NotFound" }
        "409": { description: "invalid_state: not possible in the session's state", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
  /api/v1/sessions/{id}/events:
    get:
      summary: The session's events in order (role viewer)
      description: "started, phase, layer, breakthrough_detected (xi, p_breakthrough_mm, delta_mm), t_aux_started, t_mod_started, completion_pass (pass, arc_offset_max_mm), flap_free_sensed, breakthrough_refused (xi, refused_calls: perception's call before the gate opened, its lock released), paused, resumed, trip (reason), estop, aborted, done, fault_acknowledged, recording_failed, samples_truncated, frames_dropped (frames, from_cycle, to_cycle), control_thread_stuck"
      parameters:
        - { name: id, in: path, required: true, schema: { type: integer, minimum: 1 } }
        - { name: after, in: query, required: false, schema: { type: integer, description: "only events with a larger id" } }
      responses:
        "200": { description: OK, content: { application/json: { schema: { type: object, properties: { items: { type: array, items: { $ref: "#/components/schemas/SessionEvent" } } } } } } }
        "404": { $ref: "#/components/responses/NotFound" }
  /api/v1/sessions/{id}/recording:
    get:
      summary: The session's recording (docs/recording-format.md), once it has ended (role viewer)
      parameters:
        - { name: id, in: path, required: true, schema: { type: integer, minimum: 1 } }
      responses:
        "200": { description: "application/vnd.cranio.recording", content: { application/vnd.cranio.recording: { schema: { type: string, format: binary } } } }
        "404": { description: "not_found, no_recording (not ended yet, or none)", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
  /api/v1/sessions/{id}/live:
    get:
      summary: "WebSocket: live telemetry of a session (role viewer; ?access_token= for browsers)"
      description: >
        Messages are JSON (schema: api/live-telemetry.schema.json): a snapshot on subscribe,
        then frames at the chosen rate, every event, state changes, "dropped" notices when this
        client's queue had to drop frames (events, state and end are never dropped), and an end
        message with the final session. Send
        {"type":"rate","hz":N} to change the rate, {"type":"ping"} for a pong.
      parameters:
        - { name: id, in: path, required: true, schema: { type: integer, minimum: 1 } }
        - { name: rate_hz, in: query, required: false, schema: { type: number, exclusiveMinimum: 0, maximum: 100, default: 20 }, description: "frames per second of wall time (a hurried simulation is thinned)" }
        - { name: replay, in: query, required: false, schema: { type: string, enum: ["1"] }, description: "play an ended session's recording back in the same messages (frames carry the recorded state; beliefs are one-hot)" }
        - { name: speed, in: query, required: false, schema: { type: number, minimum: 0.1, maximum: 1000, default: 10 }, description: "replay speed, × real time" }
      responses:
        "101": { description: Switching Protocols }
        "401": { $ref: "#/components/responses/Unauthorized" }
  /api/v1/estop:
    post:
      summary: Emergency stop of every live session, effective within one control cycle (any role)
      description: >
        Answered on the I/O thread, never queued behind other requests, with no lock and no
        disk (the token is checked against a snapshot; the audit entry is written afterwards).
        Every live session latches the stop, also one still arming (its create then answers
        409 estopped) or starting; the hardware's safe_stop is called at once from this
        thread. Never refused with 503 busy.
      responses:
        "200":
          description: "stopped: the sessions it reached"
          content:
            application/json:
              schema:
                type: object
                properties:
                  stopped: { type: array, items: { type: object, properties: { session_id: { type: integer }, cycle: { type: integer, description: "the cycle in flight at the request" }, started: { type: boolean } } } }
                  latched_in_us: { type: number, description: "time spent latching, µs" }
                  at: { type: string, format: date-time }
        "401": { $ref: "#/components/responses/Unauthorized" }
components:
  securitySchemes:
    bearer: { type: http, scheme: bearer }
  responses:
    Busy: { description: "The workers are saturated, the in-flight body budget or the connection cap is reached (busy); retry after the Retry-After seconds. The e-stop is never queued behind the workers", headers: { Retry-After: { schema: { type: integer } } }, content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
    BadRequest: { description: "Malformed request (invalid_json, bad_parameter, bad_path, bad_target, bad_request). invalid_json: details.byte for a syntax error, details.pointer (a JSON pointer) for a document nested deeper than details.max_depth (64) or a number out of range", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
    Unauthorized: { description: "No token, or an unknown or revoked one (unauthorized)", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
    Forbidden: { description: "The token's role is too low (forbidden); details has required_role and role", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
    NotFound: { description: "No such route or resource (not_found)", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
    TooLarge: { description: "Body over the route's limit (payload_too_large), refused on its declared length before it is read; details.limit_bytes", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
    UnsupportedMediaType: { description: "A JSON route got another content type (unsupported_media_type)", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
    Invalid: { description: "Well-formed but invalid (validation_failed, empty_body); details.field names the field", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
  schemas:
    Vec3: { type: array, items: { type: number }, minItems: 3, maxItems: 3 }
    Transform: { type: array, description: "4x4 rigid transform, rows, mm", items: { type: array, items: { type: number }, minItems: 4, maxItems: 4 }, minItems: 4, maxItems: 4 }
    Registration:
      type: object
      properties:
        id: { type: integer }
        model_id: { type: integer }
        cloud_hash: { type: string }
        T_camera_model: { $ref: "#/components/schemas/Transform" }
        T_base_camera: { $ref: "#/components/schemas/Transform" }
        T_base_model: { $ref: "#/components/schemas/Transform" }
        fitness: { type: number, description: "share of the cloud within inlier_mm of the model" }
        rmse_mm: { type: number }
        tre_mm: { type: number, description: "estimated target registration error at tre_point_mm" }
        tre_point_mm: { $ref: "#/components/schemas/Vec3" }
        coarse_method: { type: string, enum: [initial, landmarks, rotation_search, fpfh_ransac] }
        fine_method: { type: string, enum: [robust, point_to_plane, gicp] }
        converged: { type: boolean }
        fine_stage: { type: object, description: "robust only: iterations (Gauss-Newton steps), starts (1, or 7 when the guess fit poorly), basin_probes (far restarts run because the observability was low)" }
        tre_parts_mm: { type: object, description: "covariance (σ²H⁻¹ over the last stage's points, ×1.25 calibrated) and restarts (RMS of where the restarts and probes put the point)" }
        observability: { type: number, description: "λmin/λmax of the point-to-plane normal matrix; below 1e-4 the result is degenerate" }
        degenerate: { type: boolean }
        acceptable: { type: boolean, description: "fitness ≥ 0.9, not degenerate, tre_mm ≤ 2" }
        warnings: { type: array, items: { type: string } }
        time_ms: { type: object }
    Session:
      type: object
      properties:
        id: { type: integer }
        plan_id: { type: integer }
        registration_id: { type: integer, nullable: true }
        state: { type: string, enum: [created, armed, running, paused, breakthrough, residual, retracting, done, aborted, fault] }
        reason: { type: string }
        config: { type: object, description: "the request as accepted, with executor_params, T_base_model, placement, overrides, simulated and tool_twist (psi_deg, joint_margin_deg, joint_margin_untwisted_deg, closest_joint: the burr's turn about its axis chosen at arming for the arm's joint margins)" }
        truth: { type: object, nullable: true, description: "the hardware's truth report (simulation): flap_free, dural_injury, residual_mean_mm, overshoot_mm, breakthrough_time_s, …" }
        stats: { type: object, nullable: true, description: "cycles, dropped_frames, lateness_p99_ms, lateness_max_ms, stopped_at_cycle" }
        has_recording: { type: boolean }
        created_at: { type: string }
        started_at: { type: string }
        ended_at: { type: string }
        robot_id: { type: string, description: "the craniod's robot that ran it (--robot-id; '' for sessions stored before schema 4)" }
        warnings: { type: array, items: { type: string } }
    SessionEvent:
      type: object
      properties:
        id: { type: integer }
        time_s: { type: number }
        cycle: { type: integer }
        type: { type: string }
        details: { type: object }
        at: { type: string }
    Error:
      type: object
      required: [error]
      properties:
        error:
          type: object
          required: [code, message, details]
          properties:
            code: { type: string, description: "machine-readable, e.g. validation_failed" }
            message: { type: string, description: "for humans; names what is wrong and where" }
            details: { type: object, additionalProperties: true }
    System:
      type: object
      properties:
        name: { type: string, example: craniod }
        version: { type: string }
        api_version: { type: integer, example: 1 }
        plugin_abi: { type: string, example: "1.3" }
        vocabulary:
          type: object
          description: "the names the live telemetry and recordings use, in code order (core/execution/vocabulary.h)"
          properties:
            bone_states: { type: array, items: { type: string } }
            phases: { type: array, items: { type: string } }
        uptime_s: { type: number }
        schema_version: { type: integer }
        plugins:
          type: object
          properties:
            loaded: { type: integer }
            refused: { type: integer }
            planner: { type: integer }
            perception: { type: integer }
            executor: { type: integer }
            hardware: { type: integer }
        limits:
          type: object
          properties:
            max_body_bytes: { type: integer }
            max_json_body_bytes: { type: integer }
            max_header_bytes: { type: integer }
    Health:
      type: object
      properties:
        status: { type: string, enum: [ok, degraded] }
        checks:
          type: object
          properties:
            database: { type: string, enum: [ok, failing] }
            blob_store: { type: string, enum: [ok, failing] }
            robot_description: { type: string, enum: [ok, missing], description: "the cell's URDF (--cell-dir); sessions need it" }
    Token:
      type: object
      properties:
        id: { type: integer }
        name: { type: string }
        role: { type: string, enum: [viewer, planner, operator, admin] }
        prefix: { type: string, description: "first characters of the secret" }
        created_at: { type: string, format: date-time }
        created_by: { type: integer, nullable: true }
        revoked_at: { type: string, format: date-time, nullable: true }
    Plugins:
      type: object
      properties:
        host_abi: { type: string }
        loaded:
          type: array
          items:
            type: object
            properties:
              name: { type: string }
              kind: { type: string, enum: [planner, perception, executor, hardware] }
              version: { type: string }
              description: { type: string }
              abi: { type: string }
              path: { type: string }
        refused:
          type: array
          items:
            type: object
            properties:
              path: { type: string }
              name: { type: string }
              code: { type: string, example: abi_major_mismatch }
              reason: { type: string }
    AuditEntry:
      type: object
      properties:
        id: { type: integer }
        at: { type: string, format: date-time }
        token_id: { type: integer, nullable: true }
        actor: { type: string }
        action: { type: string, example: token.create }
        target: { type: string, example: token/3 }
        outcome: { type: string, enum: [ok, denied, error] }
        details: { type: object, additionalProperties: true }
    Blob:
      type: object
      properties:
        hash: { type: string }
        size_bytes: { type: integer }
        media_type: { type: string }
        created_at: { type: string, format: date-time }
        href: { type: string }
    Model:
      type: object
      properties:
        id: { type: integer }
        name: { type: string }
        kind: { type: string, enum: [mesh, ct] }
        format: { type: string, example: stl }
        import: { type: object, properties: { unit: { type: string, nullable: true }, scale_to_mm: { type: number }, iso_hu: { type: number } } }
        source_hash: { type: string }
        stats:
          type: object
          properties:
            vertices: { type: integer }
            triangles: { type: integer }
            bbox_min_mm: { type: array, items: { type: number } }
            bbox_max_mm: { type: array, items: { type: number } }
            extent_mm: { type: array, items: { type: number } }
            open_edges: { type: integer }
            non_manifold_edges: { type: integer }
            components: { type: integer }
            degenerate_triangles: { type: integer }
            surface_area_mm2: { type: number }
        volume: { type: object, nullable: true, description: "CT only: dims, spacing_mm, value_range, iso_hu" }
        created_at: { type: string, format: date-time }
        mesh_href: { type: string }
        thickness_href: { type: string }
        patient:
          type: object
          description: "A DICOM series only (PHI): patient_id, patient_name, study_uid, series_uid, study_date, modality for planners and above; {hidden: …} for a viewer"
        slice_href: { type: string, nullable: true, description: "the slice route, for a CT model (null for a mesh)" }
    PlanRequest:
      type: object
      additionalProperties: false
      required: [model_id, center_mm]
      description: "Give axis, or use_outer_normal: true. Defaults are in docs/planner.md."
      properties:
        model_id: { type: integer }
        planner: { type: string, default: spiral }
        center_mm: { type: array, items: { type: number }, minItems: 3, maxItems: 3 }
        axis: { type: array, items: { type: number }, minItems: 3, maxItems: 3, description: "n̂, pointing out of the skull" }
        use_outer_normal: { type: boolean }
        radius_mm: { type: number, default: 10 }
        depth_mm: { type: number, default: 40 }
        depth_per_turn_mm: { type: number, default: 0.5 }
        tilt_deg: { type: number, default: 75 }
        x_init: { type: array, items: { type: number } }
        reference: { type: array, items: { type: number } }
        phi_start_deg: { type: number, default: 0 }
        samples_per_turn: { type: integer, default: 360 }
        waypoint_spacing_mm: { type: number, default: 0.5 }
        smoothing_sigma_mm: { type: number, default: 1 }
        dura_margin_mm: { type: number, default: 0 }
        tool_radius_mm: { type: number, default: 2 }
        feed_mm_s: { type: number, default: 1 }
        min_thickness_mm: { type: number, default: 1 }
        max_thickness_mm: { type: number, default: 20 }
        merge_gap_mm: { type: number, default: 4, description: "air gaps along a wall line narrower than this are inside the bone (0–20 mm); docs/planner.md, Inner surface" }
        max_hole_deg: { type: number, default: 5 }
        max_surface_slope_deg: { type: number, default: 80, description: "contour steps between neighbouring wall lines steeper than this are jumps (contour_discontinuous)" }
        ball_clearance: { type: boolean, default: true, description: "raise waypoints along n̂ where the ball (not only its tip) would reach below the planned inner surface — its side over a slope across the groove, its underside where the tool leans — by at most half the tool radius (warning ball_clearance_capped beyond); false: the tip on the inner contour, as the paper (docs/planner.md, The ball's clearance)" }
    PlanMeta:
      type: object
      properties:
        id: { type: integer }
        model_id: { type: integer }
        planner: { type: string }
        created_at: { type: string, format: date-time }
        href: { type: string }
        main_csv_href: { type: string }
        aux_csv_href: { type: string }
        plan_ms: { type: number }
        summary:
          type: object
          properties:
            n_turns: { type: integer }
            delta_h_mm: { type: number }
            main_length_mm: { type: number }
            aux_length_mm: { type: number }
            expected_time_s: { type: number }
            thickness_min_mm: { type: number }
            thickness_max_mm: { type: number }
            thickness_mean_mm: { type: number }
            main_waypoints: { type: integer }
            aux_waypoints: { type: integer }
    Table:
      type: object
      properties:
        columns: { type: array, items: { type: string } }
        rows: { type: array, items: { type: array, items: { type: number } } }
    PlanResult:
      type: object
      properties:
        request: { type: object }
        frame: { type: object, properties: { origin_mm: { type: array, items: { type: number } }, u: { type: array, items: { type: number } }, v: { type: array, items: { type: number } }, n: { type: array, items: { type: number } } } }
        n_turns: { type: integer }
        delta_h_mm: { type: number }
        theta_total_rad: { type: number }
        main_length_mm: { type: number }
        aux_length_mm: { type: number }
        expected_time_s: { type: number }
        ball_clearance: { type: object, description: "the raises the ball's clearance applied (0 when off)", properties: { aux_mean_mm: { type: number }, aux_max_mm: { type: number }, main_max_mm: { type: number } } }
        thickness: { type: object, properties: { min_mm: { type: number }, max_mm: { type: number }, mean_mm: { type: number }, values_mm: { type: array, items: { type: number } } } }
        contours: { type: object, properties: { outer: { $ref: "#/components/schemas/Table" }, inner: { $ref: "#/components/schemas/Table" } } }
        gaps:
          type: array
          description: air gaps on the wall lines, by kind (merged, crossed, beyond) and φ range
          items: { type: object, properties: { kind: { type: string, enum: [merged, crossed, beyond] }, from_deg: { type: number }, to_deg: { type: number }, lines: { type: integer }, width_mm: { type: array, items: { type: number } }, depth_mm: { type: array, items: { type: number } } } }
        warnings:
          type: array
          description: air_cavity_crossed, bone_beyond_inner_surface, ball_clearance_capped
          items: { type: object, properties: { code: { type: string }, message: { type: string }, details: { type: object } } }
        main: { $ref: "#/components/schemas/Table" }
        aux: { $ref: "#/components/schemas/Table" }

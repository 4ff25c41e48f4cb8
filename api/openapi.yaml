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
      summary: A blob's bytes, with the media type it was stored with (role viewer)
      parameters:
        - { name: hash, in: path, required: true, schema: { type: string, pattern: "^[0-9a-f]{64}$" } }
      responses:
        "200": { description: The bytes, content: { application/octet-stream: { schema: { type: string, format: binary } } } }
        "400": { $ref: "#/components/responses/BadRequest" }
        "404": { $ref: "#/components/responses/NotFound" }
  /api/v1/events:
    get:
      summary: "WebSocket (role viewer): a hello message, then {type: audit, entry} per audit entry"
      description: |
        Upgrade with the usual WebSocket headers. Messages are JSON text frames:
        `{"type":"hello","server":"craniod","version":…,"api_version":1,"actor":…}` first, then
        `{"type":"audit","entry":AuditEntry}`. Send `{"type":"ping"}` to get `{"type":"pong"}`.
        A slow client loses the oldest queued messages (512 per client), never blocks the server.
      parameters:
        - { name: access_token, in: query, required: false, schema: { type: string } }
      responses:
        "101": { description: Switching protocols }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "404": { $ref: "#/components/responses/NotFound" }
components:
  securitySchemes:
    bearer: { type: http, scheme: bearer }
  responses:
    BadRequest: { description: "Malformed request (invalid_json, bad_parameter, bad_path, bad_target, bad_request)", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
    Unauthorized: { description: "No token, or an unknown or revoked one (unauthorized)", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
    Forbidden: { description: "The token's role is too low (forbidden); details has required_role and role", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
    NotFound: { description: "No such route or resource (not_found)", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
    TooLarge: { description: "Body over the limit (payload_too_large); details.limit_bytes", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
    UnsupportedMediaType: { description: "A JSON route got another content type (unsupported_media_type)", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
    Invalid: { description: "Well-formed but invalid (validation_failed, empty_body); details.field names the field", content: { application/json: { schema: { $ref: "#/components/schemas/Error" } } } }
  schemas:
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
        plugin_abi: { type: string, example: "1.0" }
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

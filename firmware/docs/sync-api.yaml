openapi: 3.0.3
info:
  title: poolcap sync API
  version: "1"
  description: |
    Served by `poolcap-syncd` on the device; used by `poolcap sync` on the laptop.

    * Only complete sessions (their directory holds `manifest.json`) are served; a session still
      recording does not exist for this API.
    * Every request needs `Authorization: Bearer <token>`, the device's sync token
      (`<state-dir>/sync-token`, 64 hex digits; `poolcapctl pair` shows it). A missing or wrong
      token gets 401 and nothing else, whatever else the request holds (a malformed `Range`
      included); the token is compared in constant time.
    * Optional TLS (`tls = yes`): a self-signed certificate made at first start; the laptop pins
      its SHA-256 fingerprint (`poolcap-syncd --print-fingerprint`) at pairing.
    * Session names are `YYYYmmddTHHMMSSZ-xxxxxx`; file paths are those listed in the manifest
      (1–4 components of `[A-Za-z0-9][A-Za-z0-9._-]*`). Anything else is 400; symlinks anywhere
      below the store root are refused (403), so nothing outside the store is reachable.
    * Sync order, which makes loss impossible: fetch manifest → fetch each file (Range to resume)
      → verify size and SHA-256 → store → acknowledge with the manifest's SHA-256. The device
      deletes a session only once acknowledged, oldest first, and only when its free space falls
      below the reserve. The acknowledgement record is `<session>/.acked` (JSON, written
      atomically); it is not part of the manifest and never served.
    * Limits: request bodies ≤ 16 KiB (413), URI and headers ≤ 8 KiB (414/400),
      `max-connections` served at once plus `max-queued` waiting; beyond that 503 with Retry-After.
servers:
  - url: http://poolcap.local:8750
security:
  - bearer: []
paths:
  /v1/status:
    get:
      operationId: getStatus
      summary: Device, store and session counts
      responses:
        "200":
          description: Status
          content:
            application/json:
              schema: { $ref: "#/components/schemas/Status" }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "503": { $ref: "#/components/responses/Busy" }
  /v1/sessions:
    get:
      operationId: listSessions
      summary: Every complete session, oldest first
      responses:
        "200":
          description: The sessions
          content:
            application/json:
              schema:
                type: object
                required: [sessions]
                properties:
                  sessions:
                    type: array
                    items: { $ref: "#/components/schemas/SessionSummary" }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "503": { $ref: "#/components/responses/Busy" }
  /v1/sessions/{name}:
    parameters:
      - $ref: "#/components/parameters/SessionName"
    get:
      operationId: getSession
      summary: One session's summary
      responses:
        "200":
          description: The session
          content:
            application/json:
              schema: { $ref: "#/components/schemas/SessionSummary" }
        "400": { $ref: "#/components/responses/BadRequest" }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "404": { $ref: "#/components/responses/NotFound" }
        "503": { $ref: "#/components/responses/Busy" }
  /v1/sessions/{name}/manifest:
    parameters:
      - $ref: "#/components/parameters/SessionName"
    get:
      operationId: getManifest
      summary: The session's manifest.json, byte for byte
      description: |
        Served verbatim so that the client can hash it; the ETag is its SHA-256. Its format is
        firmware/docs/session.md (`files[]` with `path`, `size`, `sha256`; `id`, `state`, ...).
      responses:
        "200":
          description: manifest.json
          headers:
            ETag: { schema: { type: string }, description: quoted SHA-256 of the body }
          content:
            application/json:
              schema: { $ref: "#/components/schemas/Manifest" }
        "400": { $ref: "#/components/responses/BadRequest" }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "404": { $ref: "#/components/responses/NotFound" }
        "503": { $ref: "#/components/responses/Busy" }
  /v1/sessions/{name}/files/{path}:
    parameters:
      - $ref: "#/components/parameters/SessionName"
      - name: path
        in: path
        required: true
        description: a file listed in the manifest (may contain "/", not percent-encoded)
        schema: { type: string, minLength: 1, maxLength: 255 }
    get:
      operationId: getFile
      summary: A file of the session, whole or one byte range
      parameters:
        - name: Range
          in: header
          required: false
          description: |
            One range, `bytes=a-b`, `bytes=a-` or `bytes=-n`. Anything else (several ranges,
            another unit, malformed, beyond the end) gets 416 with `Content-Range: bytes */size`
            where the size is known.
          schema: { type: string }
      responses:
        "200":
          description: The whole file
          headers:
            ETag: { schema: { type: string }, description: quoted SHA-256 from the manifest }
            Accept-Ranges: { schema: { type: string, enum: [bytes] } }
          content:
            application/octet-stream:
              schema: { type: string, format: binary }
        "206":
          description: The requested range
          headers:
            Content-Range: { schema: { type: string }, description: "bytes a-b/size" }
            ETag: { schema: { type: string } }
          content:
            application/octet-stream:
              schema: { type: string, format: binary }
        "400": { $ref: "#/components/responses/BadRequest" }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "403":
          description: The path is a symlink or not a regular file; refused
          content:
            application/json:
              schema: { $ref: "#/components/schemas/Error" }
        "404": { $ref: "#/components/responses/NotFound" }
        "416":
          description: Range not satisfiable (beyond the end, malformed, or several ranges)
          headers:
            Content-Range: { schema: { type: string }, description: "bytes */size" }
        "503": { $ref: "#/components/responses/Busy" }
  /v1/sessions/{name}/ack:
    parameters:
      - $ref: "#/components/parameters/SessionName"
    post:
      operationId: acknowledgeSession
      summary: Say the session is safely on the laptop (it may be deleted when space is needed)
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [manifest_sha256]
              properties:
                manifest_sha256:
                  type: string
                  pattern: "^[0-9a-f]{64}$"
                  description: SHA-256 of the manifest bytes the laptop verified the files against
      responses:
        "200":
          description: Acknowledged (repeating it is harmless)
          content:
            application/json:
              schema:
                type: object
                required: [name, acknowledged, acked_utc]
                properties:
                  name: { type: string }
                  acknowledged: { type: boolean, enum: [true] }
                  acked_utc: { type: string }
        "400": { $ref: "#/components/responses/BadRequest" }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "404": { $ref: "#/components/responses/NotFound" }
        "409":
          description: The manifest on the device is not the one given; fetch it again
          content:
            application/json:
              schema: { $ref: "#/components/schemas/Error" }
        "413":
          description: Body too large
          content:
            application/json:
              schema: { $ref: "#/components/schemas/Error" }
        "500":
          description: The acknowledgement record could not be written
          content:
            application/json:
              schema: { $ref: "#/components/schemas/Error" }
        "503": { $ref: "#/components/responses/Busy" }
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
  parameters:
    SessionName:
      name: name
      in: path
      required: true
      description: "YYYYmmddTHHMMSSZ-xxxxxx (UTC start and a 6-hex-digit id)"
      schema: { type: string, pattern: "^[0-9]{8}T[0-9]{6}Z-[0-9a-f]{6}$" }
  responses:
    BadRequest:
      description: Not a valid session name, file path or body
      content:
        application/json:
          schema: { $ref: "#/components/schemas/Error" }
    Unauthorized:
      description: Missing or wrong token
      headers:
        WWW-Authenticate: { schema: { type: string } }
      content:
        application/json:
          schema: { $ref: "#/components/schemas/Error" }
    NotFound:
      description: No such complete session, or the file is not in its manifest
      content:
        application/json:
          schema: { $ref: "#/components/schemas/Error" }
    Busy:
      description: Too many connections; retry after the given seconds
      headers:
        Retry-After: { schema: { type: integer } }
      content:
        application/json:
          schema: { $ref: "#/components/schemas/Error" }
  schemas:
    Error:
      type: object
      required: [error, message]
      properties:
        error: { type: string, description: a short machine-readable code }
        message: { type: string, description: a sentence for the coach }
    Status:
      type: object
      required: [api, device, version, time_utc, tls, sessions, store]
      properties:
        api: { type: integer, enum: [1] }
        device: { type: string }
        version: { type: string }
        time_utc: { type: string }
        tls: { type: boolean }
        tls_fingerprint: { type: string, nullable: true }
        sessions:
          type: object
          required: [complete, acknowledged, unacknowledged, recording]
          properties:
            complete: { type: integer, minimum: 0 }
            acknowledged: { type: integer, minimum: 0 }
            unacknowledged: { type: integer, minimum: 0 }
            recording: { type: integer, minimum: 0, description: directories without a manifest yet }
        store:
          type: object
          required: [free_bytes, total_bytes, reserve_bytes]
          properties:
            free_bytes: { type: integer, minimum: 0 }
            total_bytes: { type: integer, minimum: 0 }
            reserve_bytes: { type: integer, minimum: 0 }
    SessionSummary:
      type: object
      required: [name, state, files, bytes, manifest_sha256, acknowledged]
      properties:
        name: { type: string, pattern: "^[0-9]{8}T[0-9]{6}Z-[0-9a-f]{6}$" }
        id: { nullable: true, description: the manifest's id }
        state: { type: string, enum: [complete, recovered] }
        athlete: { nullable: true }
        started_utc: { nullable: true }
        duration_s: { type: number, nullable: true }
        frames: { type: integer, nullable: true }
        files: { type: integer, minimum: 0 }
        bytes: { type: integer, minimum: 0, description: sum of the listed files }
        manifest_sha256: { type: string, pattern: "^[0-9a-f]{64}$" }
        acknowledged: { type: boolean }
        acked_utc: { type: string, nullable: true }
    Manifest:
      type: object
      required: [files]
      properties:
        id: { type: string }
        state: { type: string }
        files:
          type: array
          items:
            type: object
            required: [path, size, sha256]
            properties:
              path: { type: string }
              size: { type: integer, minimum: 0 }
              sha256: { type: string, pattern: "^[0-9a-f]{64}$" }

openapi: 3.1.0
info:
  title: routelore
  version: 0.6.0
  summary: Delivery stop sequences learned from drivers' history.
  description: |
    Every error is an RFC 9457 `application/problem+json` document; `field` names the bad
    field as a JSON path (`stops[3].lat`). Every response carries an `x-request-id` header
    (the request's own, or a new one).

    In request bodies an optional field may be `null`, which means the same as leaving it
    out (the challenge's files write missing values as `null`). An `integer` may be written
    as a whole number in either JSON spelling (`3` or `3.0`).

    Limits (`maxItems` below) are this server's defaults; a server started with other
    limits (`routelore serve --help`) answers 422 naming the field beyond them.

    Connections: a request's headers must arrive within 10 s of its first byte
    (`--header-read-timeout-ms`), a connection with no request in flight is closed after
    60 s (`--idle-timeout-ms`), and past `--max-connections` (512) open connections a new
    one is answered 503 (`application/problem+json`, `Retry-After: 1`) and closed at once,
    whatever its request.
  license:
    name: MIT OR Apache-2.0
    identifier: MIT OR Apache-2.0
servers:
  - url: http://127.0.0.1:8080
paths:
  /healthz:
    get:
      operationId: healthz
      summary: The process is alive.
      responses:
        "200":
          description: Alive.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Health"}
  /readyz:
    get:
      operationId: readyz
      summary: Ready to route (database reachable and, on SQLite, intact at start-up; a model loaded; not draining).
      responses:
        "200":
          description: Ready.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Readiness"}
        "503":
          description: Not ready; the body says why.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Readiness"}
  /metrics:
    get:
      operationId: metrics
      summary: Prometheus metrics (text exposition format).
      responses:
        "200":
          description: Metrics.
          content:
            text/plain:
              schema: {type: string}
  /openapi.yaml:
    get:
      operationId: openapi
      summary: This document.
      responses:
        "200":
          description: The OpenAPI description.
          content:
            application/yaml:
              schema: {type: string}
  /:
    get:
      operationId: page
      summary: The web page over this API (routes on a map, models, training), for a browser.
      description: >-
        Static files compiled into the binary; the page calls only this origin. Its
        responses carry `Content-Security-Policy` (scripts, styles and requests from this
        origin only; images also from the `--map-tiles` origin when one is set),
        `X-Content-Type-Options: nosniff`, `Referrer-Policy: no-referrer` and
        `X-Frame-Options: DENY`.
      responses:
        "200":
          description: The page.
          headers:
            Content-Security-Policy: {$ref: "#/components/headers/ContentSecurityPolicy"}
          content:
            text/html:
              schema: {type: string}
  /ui/{asset}:
    get:
      operationId: pageAsset
      summary: A file of the web page (its script and style, and the vendored Leaflet with its licence).
      parameters:
        - name: asset
          in: path
          required: true
          schema: {$ref: "#/components/schemas/PageAsset"}
          description: Another name is 404.
      responses:
        "200":
          description: The file.
          headers:
            Content-Security-Policy: {$ref: "#/components/headers/ContentSecurityPolicy"}
          content:
            text/javascript:
              schema: {type: string}
            text/css:
              schema: {type: string}
            text/plain:
              schema: {type: string}
        "404": {$ref: "#/components/responses/NotFound"}
  /route:
    post:
      operationId: route
      summary: Sequence one route with the active model.
      description: >-
        Deterministic: the same request (with the same `options.seed` and
        `options.iterations`) gives the same route, unless the time cap stopped the solver,
        which the response's warnings say.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/RouteRequest"}
      responses:
        "200":
          description: The recommended sequence.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/RouteResponse"}
        "400": {$ref: "#/components/responses/MalformedJson"}
        "408": {$ref: "#/components/responses/RequestTimeout"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "422": {$ref: "#/components/responses/InvalidField"}
        "500": {$ref: "#/components/responses/Internal"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /routes:
    post:
      operationId: routes
      summary: Sequence a batch of routes; one bad route fails only its own entry.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/RoutesRequest"}
      responses:
        "200":
          description: One result per route, in request order.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/RoutesResponse"}
        "400": {$ref: "#/components/responses/MalformedJson"}
        "408": {$ref: "#/components/responses/RequestTimeout"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "422": {$ref: "#/components/responses/InvalidField"}
        "500": {$ref: "#/components/responses/Internal"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /score:
    post:
      operationId: score
      summary: Score proposed sequences against actual ones (the `routelore score` command over HTTP).
      description: >-
        The Last Mile Routing Research Challenge score (lower is better). Routes of
        `actual_sequences` without travel times are skipped. An invalid proposal (a missing
        route, a missing or extra stop, bad positions) is not an error: its route is
        `valid: false` with a `reason`, scored with `invalid_sequence_scores` when given.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/ScoreRequest"}
      responses:
        "200":
          description: Per-route scores and their mean, as `routelore score --json` prints them.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/ScoreResponse"}
        "400": {$ref: "#/components/responses/MalformedJson"}
        "408": {$ref: "#/components/responses/RequestTimeout"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "422": {$ref: "#/components/responses/InvalidField"}
        "500": {$ref: "#/components/responses/Internal"}
  /history:
    post:
      operationId: storeHistory
      summary: Store driven routes for training, in the challenge's file shapes; idempotent by route id.
      description: >-
        A route without `travel_times` is given the road-routing engine's (`serve
        --osrm-url`, OSRM's `/table`) when the server has one, fetched here once and stored
        with the route (`travel_time_source: osrm`), so training reads it as if it had been
        sent and never asks the engine. A pair the engine has no route for gets the
        great-circle time at 8 m/s and a warning naming it. When the engine gives no
        answer: under `--engine-fallback great-circle` the route is stored without a matrix
        (training times it with great-circle distances, as without an engine) and a warning
        names it; under `error` the answer is 503 `travel-times-unavailable` with
        `Retry-After`, and nothing of the request is stored. Without an engine, routes
        are stored as sent.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/HistoryRequest"}
      responses:
        "200":
          description: What was stored.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/HistoryResponse"}
        "400": {$ref: "#/components/responses/MalformedJson"}
        "408": {$ref: "#/components/responses/RequestTimeout"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "422": {$ref: "#/components/responses/InvalidField"}
        "500": {$ref: "#/components/responses/Internal"}
        "503": {$ref: "#/components/responses/UploadsBusy"}
    get:
      operationId: listHistory
      summary: Stored history routes (without their stops), newest first, a page at a time.
      description: >-
        Filters combine: a station, and a date range (inclusive; `from_date` not after
        `to_date`, else 422 naming `to_date`). Routes without a date match no date filter.
        The order is the route's date, newest first, then its route id (ascending, in the
        database's text order), and routes without a date come after every dated one (by
        route id among themselves). Pages are keyed by the last route's (date, route id),
        not by an offset: pass the response's `next_cursor` as `cursor` for the next page,
        until it is `null`; a route stored meanwhile neither repeats nor hides another. A
        parameter given twice, unknown, empty or out of range is answered 422 naming it,
        and so is a `cursor` that is not a `next_cursor` of this version (a route id, as
        cursors were before version 0.5 of this document).
      parameters:
        - name: station
          in: query
          required: false
          schema: {type: string, minLength: 1, pattern: "^[^\\x00]+$"}
          description: A station code (`DBO1`).
        - name: from_date
          in: query
          required: false
          schema: {type: string, format: date}
        - name: to_date
          in: query
          required: false
          schema: {type: string, format: date}
        - name: limit
          in: query
          required: false
          schema: {type: integer, minimum: 1, maximum: 500, default: 50}
          description: Routes per page, at most 500.
        - name: cursor
          in: query
          required: false
          schema: {type: string, minLength: 1, pattern: "^[^\\x00]+$"}
          description: >-
            `next_cursor` of the previous page, as it is (its content is not part of the
            API): the routes after it in the listing's order.
      responses:
        "200":
          description: One page of routes.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/HistoryPage"}
        "422": {$ref: "#/components/responses/InvalidField"}
        "500": {$ref: "#/components/responses/Internal"}
  /history/stats:
    get:
      operationId: historyStats
      summary: Stored routes per station.
      responses:
        "200":
          description: Counts.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/HistoryStats"}
        "500": {$ref: "#/components/responses/Internal"}
  /history/{route_id}:
    get:
      operationId: getHistoryRoute
      summary: One stored route, as a POST /route request with its driven order.
      description: >-
        `request` is the route as training reads it (station, stops with zones and
        service times, travel times by node id when stored), ready to send to
        `POST /route`: with `departure_time` (the stored date and departure time, UTC)
        and the stops' time windows when the route has both, without windows otherwise
        (POST /route needs a departure to place them). `actual_sequence` is the driver's
        order of its node ids, the station first.
      parameters:
        - name: route_id
          in: path
          required: true
          schema: {type: string}
      responses:
        "200":
          description: The route.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/HistoryRoute"}
        "404": {$ref: "#/components/responses/NotFound"}
        "500": {$ref: "#/components/responses/Internal"}
  /models:
    get:
      operationId: listModels
      summary: All models, newest first (metadata and metrics, not the artifacts).
      responses:
        "200":
          description: The models.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/ModelList"}
        "500": {$ref: "#/components/responses/Internal"}
  /models/{version}:
    get:
      operationId: getModel
      summary: One model's metadata and metrics.
      parameters:
        - {$ref: "#/components/parameters/Version"}
      responses:
        "200":
          description: The model.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Model"}
        "404": {$ref: "#/components/responses/NotFound"}
        "422": {$ref: "#/components/responses/InvalidField"}
        "500": {$ref: "#/components/responses/Internal"}
  /models/{version}/activate:
    post:
      operationId: activateModel
      summary: Make this model the active one and serve it (roll forward or back); every replica on the database serves it within moments (a PostgreSQL notification) or, at worst, its next `--model-check-ms`.
      parameters:
        - {$ref: "#/components/parameters/Version"}
      responses:
        "200":
          description: The model, now active.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Model"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
        "422": {$ref: "#/components/responses/InvalidField"}
        "500": {$ref: "#/components/responses/Internal"}
  /train:
    post:
      operationId: startTraining
      summary: Start a training job in the background.
      parameters:
        - name: Idempotency-Key
          in: header
          required: false
          description: >-
            Repeating a request with the same key returns the first job (202, its current
            status); the same key with a different body is refused with 422 naming
            `Idempotency-Key`, as the IETF Idempotency-Key draft has it. The header is given
            at most once (repeated: 422).
          schema: {type: string, minLength: 1, maxLength: 255, pattern: "^[!-~]+$"}
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/TrainRequest"}
      responses:
        "202":
          description: Accepted; poll the `Location`.
          headers:
            Location:
              description: "`/train/{id}`"
              schema: {type: string}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/JobAccepted"}
        "400": {$ref: "#/components/responses/MalformedJson"}
        "408": {$ref: "#/components/responses/RequestTimeout"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "422":
          description: >-
            A field is missing, unknown, of the wrong type or out of range; or the
            `Idempotency-Key` was already used with a different body. `field` names it.
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "500": {$ref: "#/components/responses/Internal"}
  /train/{id}:
    get:
      operationId: getTrainingJob
      summary: A training job's status, progress, metrics and resulting model.
      parameters:
        - {$ref: "#/components/parameters/JobId"}
      responses:
        "200":
          description: The job.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "404": {$ref: "#/components/responses/NotFound"}
        "500": {$ref: "#/components/responses/Internal"}
    delete:
      operationId: cancelTrainingJob
      summary: Cancel a job (at once when queued; a running job stops at its next check, within about a second on whichever replica runs it).
      parameters:
        - {$ref: "#/components/parameters/JobId"}
      responses:
        "200":
          description: Cancelled.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "202":
          description: Running; cancellation requested.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
        "500": {$ref: "#/components/responses/Internal"}
components:
  parameters:
    Version:
      name: version
      in: path
      required: true
      description: A positive integer in plain decimal (`1`; `01`, `+1` and `0` are 422).
      schema: {type: integer, minimum: 1, maximum: 9223372036854775807}
    JobId:
      name: id
      in: path
      required: true
      schema: {type: string}
  headers:
    ContentSecurityPolicy:
      description: >-
        `default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data:
        [the --map-tiles origin]; connect-src 'self'; font-src 'self'; base-uri 'none';
        form-action 'none'; frame-ancestors 'none'`
      required: true
      schema: {type: string}
  responses:
    MalformedJson:
      description: The body is not JSON.
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    InvalidField:
      description: A field is missing, unknown, of the wrong type or out of range; `field` names it.
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    RequestTimeout:
      description: The body did not arrive within the server's body timeout (`--body-read-timeout-ms`, 30 s by default).
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    PayloadTooLarge:
      description: The body exceeds the server's limit (`--max-body-bytes`); a declared `Content-Length` above it is refused before the body is read.
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    UnsupportedMediaType:
      description: >-
        The body is not sent as `application/json`, or is sent with a `Content-Encoding`
        (compressed bodies are not supported: send it uncompressed).
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    NotFound:
      description: No such resource.
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    Conflict:
      description: The resource's state does not allow this.
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    Unavailable:
      description: >-
        No model loaded, routing not available, all solve slots busy (then with
        `Retry-After`), or, under `serve --engine-fallback error`, the road-routing engine
        gave no travel times for a route without them (`type`
        `urn:routelore:problem:travel-times-unavailable`, with `Retry-After`: the circuit
        breaker's pause, at most 60 s).
      headers:
        Retry-After:
          description: >-
            Seconds to wait (when overloaded): the requests ahead of a retry (those waiting
            for a slot plus those being solved) times the recent mean solve time, divided
            by the number of solve slots, rounded up; at least 1, at most 60. When the
            road-routing engine is down: the circuit breaker's pause (1 to 60).
          schema: {type: integer}
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    UploadsBusy:
      description: >-
        All upload slots are busy: `--max-concurrent-uploads` (default 2) `POST /history`
        bodies are being read and stored already. Answered as soon as the headers are
        read, before any of the body; retry after `Retry-After`. Or, under `serve
        --engine-fallback error`, the road-routing engine gave no travel times for a
        route that came without them (`type` `urn:routelore:problem:travel-times-unavailable`):
        nothing of the request is stored.
      headers:
        Retry-After:
          description: >-
            Seconds to wait before retrying: 5 when the slots are busy; the circuit
            breaker's pause (1 to 60) when the engine is down.
          required: true
          schema: {type: integer, minimum: 1}
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    Internal:
      description: The server failed; the request id is in its logs.
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
  schemas:
    Problem:
      type: object
      description: An RFC 9457 problem document, the body of every error.
      required: [type, title, status, detail]
      properties:
        type: {type: string, description: "`urn:routelore:problem:<kind>`"}
        title: {type: string}
        status: {type: integer}
        detail: {type: string}
        field: {type: string, description: "JSON path of the bad field, e.g. `stops[3].lat`."}
    Health:
      type: object
      required: [status]
      properties:
        status: {type: string, const: ok}
    Readiness:
      type: object
      required: [ready, database, database_integrity, model_loaded, serving_version, active_version, model_error, model_notifications, draining, backend]
      properties:
        ready: {type: boolean}
        database: {type: boolean}
        database_integrity:
          type: string
          description: >-
            SQLite: `ok`, or the first problem `PRAGMA quick_check` found when the server
            started (the server then stays not ready until the file is repaired and the
            server restarted). PostgreSQL: `not_checked` (it keeps its own page checksums;
            this does not make the server not ready).
        model_loaded: {type: boolean}
        serving_version:
          type: [integer, "null"]
          description: The model version this replica routes with (null for none, or a `--model` file).
        active_version:
          type: [integer, "null"]
          description: >-
            The database's active model version at this replica's last check (every
            `--model-check-ms`, and at once on a PostgreSQL notification of a change). It
            differs from `serving_version` only briefly, or while `model_error` is set.
        model_error:
          type: [string, "null"]
          description: >-
            Why the active version could not be loaded (e.g. an artifact of a newer format):
            the replica keeps serving `serving_version`, stays ready, retries at every check,
            and `routelore_model_behind` is 1 until it loads.
        model_notifications: {$ref: "#/components/schemas/ModelNotifications"}
        draining: {type: boolean}
        backend: {$ref: "#/components/schemas/DatabaseBackend"}
    ModelNotifications:
      type: string
      enum: [listening, reconnecting, "off", unsupported]
      description: >-
        Whether this replica hears of model changes (and new training tasks) at once:
        `listening` (PostgreSQL), `reconnecting` (its listening connection is down; the
        periodic check still runs), `off` (`--model-notifications false`, or serving a
        `--model` file), `unsupported` (SQLite: one replica).
    DatabaseBackend:
      type: string
      enum: [sqlite, postgres]
    PageAsset:
      type: string
      enum: [app.js, app.css, leaflet.js, leaflet.css, leaflet-LICENSE.txt]
    RouteRequest:
      type: object
      additionalProperties: false
      required: [station, stops]
      description: >-
        Node ids (the station's and every stop's) are distinct. `travel_times`, when given,
        covers every node: a matrix of `1 + len(stops)` rows of as many numbers, or a row
        for every node id with an entry for every other node id. A time window does not end
        before it starts. A request breaking one of these rules (which JSON Schema cannot
        say) is answered with 422 naming the field.
      properties:
        route_id:
          type: [string, "null"]
          description: Echoed in logs; `request` when absent.
        departure_time:
          type: [string, "null"]
          format: date-time
          description: >-
            When the vehicle leaves the station (RFC 3339). Needed when any stop has a
            `time_window` (422 naming `departure_time` otherwise); the response's schedule
            then also gives each time as RFC 3339 (UTC).
        station: {$ref: "#/components/schemas/Station"}
        stops:
          type: array
          minItems: 1
          maxItems: 1000
          description: At most `--max-stops` (1000) stops, besides the station.
          items: {$ref: "#/components/schemas/Stop"}
        travel_times:
          description: >-
            `null` or absent: the server's road-routing engine's times when it has one
            (`serve --osrm-url`), else the great-circle distance over the model's speed
            (the answer's `travel_time_source` says which).
          oneOf:
            - {$ref: "#/components/schemas/TravelTimes"}
            - {type: "null"}
        options:
          oneOf:
            - {$ref: "#/components/schemas/RouteOptions"}
            - {type: "null"}
    Station:
      type: object
      additionalProperties: false
      required: [lat, lng]
      description: >-
        `code` selects the station's learned preferences; `id` is its node id in
        `travel_times`. At least one is given, and each defaults to the other, so a
        station without `id` needs a non-empty `code`.
      # The rule above as JSON Schema: unless `id` is a string, `code` is a non-empty one.
      # (An `if`, not an `anyOf` of two alternatives, so that generators see one object.)
      if:
        not:
          required: [id]
          properties:
            id: {type: string}
      then:
        required: [code]
        properties:
          code: {type: string, minLength: 1}
      properties:
        id: {type: [string, "null"], minLength: 1}
        code: {type: [string, "null"]}
        lat: {type: number, minimum: -90, maximum: 90}
        lng: {type: number, minimum: -180, maximum: 180}
    Stop:
      type: object
      additionalProperties: false
      required: [id, lat, lng]
      properties:
        id: {type: string, minLength: 1}
        lat: {type: number, minimum: -90, maximum: 90}
        lng: {type: number, minimum: -180, maximum: 180}
        zone_id:
          type: [string, "null"]
          description: "`null` or empty: the stop has no zone."
        service_time_s:
          type: [number, "null"]
          minimum: 0
          maximum: 1000000000
          description: Seconds spent at the stop (0 when absent), at most 10^9.
        time_window:
          oneOf:
            - {$ref: "#/components/schemas/TimeWindow"}
            - {type: "null"}
    TimeWindow:
      type: object
      additionalProperties: false
      required: [start, end]
      description: >-
        When service may start. A stop reached before `start` waits until it; one
        reached after `end` is late (see `RouteResponse.schedule`).
      properties:
        start: {type: string, format: date-time}
        end: {type: string, format: date-time, description: Not before `start`.}
    TravelTimes:
      description: >-
        Seconds (at most 10^9); a matrix in node order (station, then stops) or the
        challenge's map of maps `{from_id: {to_id: seconds}}`. The diagonal (a node to
        itself) is not checked, and reads as 0.
      oneOf:
        - {$ref: "#/components/schemas/TravelTimeMatrix"}
        - {$ref: "#/components/schemas/TravelTimeMap"}
    TravelTimeMatrix:
      type: array
      description: Row i, column j is the time from node i to node j (station first, then the stops in order).
      items:
        type: array
        items: {type: number, minimum: 0, maximum: 1000000000}
    TravelTimeMap:
      type: object
      description: "`{from_id: {to_id: seconds}}`"
      additionalProperties: {$ref: "#/components/schemas/TravelTimeRow"}
    TravelTimeRow:
      type: object
      description: "`{to_id: seconds}`"
      additionalProperties: {type: number, minimum: 0, maximum: 1000000000}
    RouteOptions:
      type: object
      additionalProperties: false
      properties:
        method:
          default: sop
          oneOf:
            - {$ref: "#/components/schemas/RouteMethod"}
            - {type: "null"}
        iterations:
          type: [integer, "null"]
          minimum: 1
          maximum: 1000000
          default: 1000
          description: >-
            Solver iterations (ILS kicks) per TSP call (a route makes two). This budget
            makes routing deterministic: the same request and seed give the same route.
        time_budget_ms:
          type: [integer, "null"]
          minimum: 1
          maximum: 18446744073709551615
          description: >-
            A safety cap in milliseconds per TSP call, defaulting to the server's default
            (1000) and capped to its maximum (10000, with a warning). When the cap, not
            `iterations`, stops the solver, the response warns that the route may differ
            between runs.
        seed: {type: [integer, "null"], minimum: 0, maximum: 18446744073709551615, default: 0}
        time_windows:
          default: soft
          oneOf:
            - {$ref: "#/components/schemas/TimeWindowPolicy"}
            - {type: "null"}
        geometry:
          type: [boolean, "null"]
          default: false
          description: >-
            `true`: the answer's `geometry` is the road path of the planned order, from the
            server's road-routing engine (OSRM's `/route` service; docs/road-networks.md).
            When the server has no engine (`serve --osrm-url`) or the engine gives no
            path, the answer has no `geometry` and a warning says why; the route itself
            is answered as without it.
        lateness_weight:
          type: [number, "null"]
          exclusiveMinimum: 0
          maximum: 1000000
          description: >-
            Under `time_windows: soft`, how many seconds of travel a second of lateness
            costs, in both stages (turned into each stage's cost units by the ratio of
            its mean arc to the mean travel time). Default: the weight training chose on
            the station's history with windows (`params.validation.lateness_weights`,
            with how its zone order keeps windows), else 1. Smaller keeps more zone runs and misses more windows; from about 10
            up it behaves like `strict` (docs/time-windows.md, "The modes").
    RouteMethod:
      type: string
      enum: [sop, markov_distance, markov, distance, travel_time]
      description: >-
        Stage 1 (zone order): `sop` the station's learned zone weights,
        `markov_distance`, `markov` or `distance` the fixed variants. Stage 2 (stop
        order) of all of these uses the paper's zone penalties (2,1,2,4,2,4,6), which
        beat learned stage-2 weights on every measurement. `travel_time` is a plain
        TSP on travel time, without zones.
    TimeWindowPolicy:
      type: string
      enum: [soft, strict, ignore]
      description: >-
        How both stages treat the stops' time windows (docs/time-windows.md). Each
        zone gets a window from its stops' windows and an estimate of the time spent
        in it, so the zone order (stage 1) sees time too; the stop order (stage 2)
        keeps the stops' own windows. Lateness is measured as the tour's time warp
        (how far the vehicle would have to go back in time to reach every late stop
        by its window's end; zero exactly when no stop is late). `soft` (default):
        lateness is weighed against each stage's learned costs, a second late costing
        as much as a second of travel, so a zone run is broken only when that saves
        more lateness than it costs. `strict`: lateness first, then the learned
        costs, in both stages (for windows that are hard). `ignore`: the order is the
        one without windows; the schedule still reports lateness. Before version
        0.2 of this document `soft` meant what `strict` means now, with the zone
        order blind to windows.
    RoutesRequest:
      type: object
      additionalProperties: false
      required: [routes]
      properties:
        routes:
          type: array
          maxItems: 500
          description: >-
            At most `--max-batch-routes` (500) entries. Each entry is validated on its own:
            an entry that is not a valid RouteRequest (whatever its JSON type) gets an
            `error` result naming `routes[i]...`, and the other entries are still routed.
          items: {$ref: "#/components/schemas/RouteRequest"}
    RoutesResponse:
      type: object
      required: [results]
      properties:
        results:
          type: array
          description: In request order, one per entry.
          items: {$ref: "#/components/schemas/BatchResult"}
    BatchResult:
      description: One entry's result; `error` for an entry that failed on its own.
      oneOf:
        - {$ref: "#/components/schemas/BatchRoute"}
        - {$ref: "#/components/schemas/BatchError"}
    BatchRoute:
      type: object
      required: [route]
      additionalProperties: false
      properties:
        route: {$ref: "#/components/schemas/RouteResponse"}
    BatchError:
      type: object
      required: [error]
      additionalProperties: false
      properties:
        error: {$ref: "#/components/schemas/Problem"}
    ScheduleEntry:
      type: object
      required: [id, arrival_s, wait_s, departure_s, late_s]
      description: >-
        One node's times in seconds after the departure, by these rules: arrival =
        previous departure + travel time; a stop reached before its window opens waits
        until it opens; departure = arrival + wait + service time; `late_s` = max(0,
        arrival - window end). The station has no service time.
      properties:
        id: {type: string}
        arrival_s: {type: number}
        wait_s: {type: number}
        departure_s: {type: number}
        late_s: {type: number}
        arrival: {type: string, format: date-time, description: "Only when the request had `departure_time` (and the time is before the year 10000)."}
        departure: {type: string, format: date-time, description: "Only when the request had `departure_time` (and the time is before the year 10000)."}
    RouteResponse:
      type: object
      required: [sequence, zone_sequence, total_travel_time_s, transitions, method, model_version, solve_ms, warnings, schedule, duration_s, late_stops, total_late_s, travel_time_source]
      properties:
        travel_time_source: {$ref: "#/components/schemas/TravelTimeSource"}
        geometry: {$ref: "#/components/schemas/LineString"}
        sequence:
          type: array
          description: The station id, then the stop ids in visiting order.
          items: {type: string}
        schedule:
          type: array
          description: >-
            One entry per node of `sequence` (the station first, at 0), then one for the
            return to the station.
          items: {$ref: "#/components/schemas/ScheduleEntry"}
        duration_s: {type: number, description: Back at the station, seconds after the departure.}
        late_stops: {type: integer, minimum: 0, description: Stops reached after their window's end.}
        total_late_s: {type: number, minimum: 0, description: Their lateness summed.}
        zone_sequence:
          type: array
          items: {type: string}
        total_travel_time_s: {type: number}
        transitions: {$ref: "#/components/schemas/ZoneTransitions"}
        method: {type: string}
        model_version: {type: [integer, "null"]}
        solve_ms: {type: number}
        warnings:
          type: array
          description: >-
            Anything the caller should know: capped budgets, a station the model has
            not seen (its zones are then ordered from distances and zone ids with the
            weights pooled over the model's stations), zones never seen, and one
            warning per late stop (the first 10 in route order, then one with the count
            of the rest). With a road-routing engine (`serve --osrm-url`): that it gave
            no times and great-circle times were used instead (`--engine-fallback
            great-circle`); the node pairs it has no road route for (`null`), planned with
            great-circle times, the first 10 named `from -> to`; and the nodes it snapped
            onto a road farther than `--osrm-snap-warn-m` (500 m) away, the first 10
            named with the distance. With `options.geometry`: why the answer has no
            `geometry` (no engine, or the engine's failure).
          items: {type: string}
    LineString:
      type: object
      required: [type, coordinates]
      additionalProperties: false
      description: >-
        A GeoJSON (RFC 7946) `LineString`: the road path from the station through the stops
        in `sequence` order and back to the station, as the road-routing engine drives it
        (each stop where the engine put it on a road; `[longitude, latitude]` pairs,
        WGS 84). Only with `options.geometry: true` and an engine that answered.
      properties:
        type: {$ref: "#/components/schemas/LineStringType"}
        coordinates:
          type: array
          minItems: 2
          items:
            type: array
            minItems: 2
            maxItems: 2
            items: {type: number, minimum: -180, maximum: 180}
    LineStringType:
      type: string
      enum: [LineString]
    TravelTimeSource:
      type: string
      enum: [request, osrm, great_circle]
      description: >-
        Where the route's travel times came from: `request`, its own `travel_times`
        (which always win); `osrm`, the server's road-routing engine (`serve
        --osrm-url`, its `/table` durations); `great_circle`, great-circle distance over
        the model's speed (no matrix and no engine, or the engine gave no answer, which
        a warning then says).
    ZoneTransitions:
      type: object
      required: [same, next, next2, prev, prev2, far]
      properties:
        same: {type: integer}
        next: {type: integer}
        next2: {type: integer}
        prev: {type: integer}
        prev2: {type: integer}
        far: {type: integer}
    HistoryRequest:
      type: object
      additionalProperties: false
      required: [route_data, actual_sequences]
      description: The challenge's own file contents (route_data.json, actual_sequences.json, travel_times.json, package_data.json) for a set of routes.
      properties:
        route_data: {$ref: "#/components/schemas/HistoryRouteData"}
        actual_sequences: {$ref: "#/components/schemas/HistoryActualSequences"}
        travel_times:
          oneOf:
            - {$ref: "#/components/schemas/HistoryTravelTimes"}
            - {type: "null"}
        package_data:
          oneOf:
            - {$ref: "#/components/schemas/HistoryPackageData"}
            - {type: "null"}
    # The challenge's files as they are: the server reads them as the challenge's readers do
    # and rejects a route it cannot read (HistoryResponse.rejected), not the whole upload.
    HistoryRouteData:
      type: object
      additionalProperties: true
      description: 'route_data.json, `{route_id: {station_code, date_YYYY_MM_DD, departure_time_utc, route_score, stops}}`.'
    HistoryActualSequences:
      type: object
      additionalProperties: true
      description: 'actual_sequences.json, `{route_id: {"actual": {stop_id: position}}}`.'
    HistoryTravelTimes:
      type: object
      additionalProperties: true
      description: 'travel_times.json, `{route_id: {from_stop: {to_stop: seconds}}}`.'
    HistoryPackageData:
      type: object
      additionalProperties: true
      description: 'package_data.json, `{route_id: {stop_id: {package_id: {...}}}}`.'
    ScoreRequest:
      type: object
      additionalProperties: false
      required: [actual_sequences, proposed_sequences, travel_times]
      description: >-
        The challenge's own file contents (actual_sequences.json, proposed_sequences.json,
        travel_times.json, invalid_sequence_scores.json). The reference side must be
        scorable: each route's actual positions are exactly 0..n-1, and a route of
        `actual_sequences` that has travel times has a square matrix of numbers over its
        stops (every row names the same stops, the actual ones among them); otherwise 422
        names the route.
      properties:
        actual_sequences: {$ref: "#/components/schemas/ActualSequences"}
        proposed_sequences: {$ref: "#/components/schemas/ProposedSequences"}
        travel_times: {$ref: "#/components/schemas/ScoreTravelTimes"}
        invalid_sequence_scores:
          oneOf:
            - {$ref: "#/components/schemas/InvalidSequenceScores"}
            - {type: "null"}
    ActualSequences:
      type: object
      description: '{route_id: {"actual": {stop_id: position}}}'
      additionalProperties: {$ref: "#/components/schemas/ActualSequence"}
    ActualSequence:
      type: object
      properties:
        actual: {$ref: "#/components/schemas/ActualPositions"}
    ActualPositions:
      type: object
      description: "`{stop_id: position}`, the positions exactly 0..n-1."
      additionalProperties: {type: integer, minimum: 0}
    ProposedSequences:
      type: object
      description: >-
        {route_id: {"proposed": {stop_id: position}}}. A proposal that is not a
        permutation of the route's stops is not an error: its route is `valid: false`.
      additionalProperties: {$ref: "#/components/schemas/ProposedSequence"}
    ProposedSequence:
      type: object
      properties:
        proposed: {$ref: "#/components/schemas/ProposedPositions"}
    ProposedPositions:
      type: object
      description: "`{stop_id: position}`"
      additionalProperties: {type: [number, "null"]}
    ScoreTravelTimes:
      type: object
      description: >-
        {route_id: {from_stop: {to_stop: seconds}}}. `null` seconds (unknown) are only
        allowed in routes that are not scored (not in `actual_sequences`).
      additionalProperties:
        description: "`null`: the route has no travel times (so it is skipped)."
        oneOf:
          - {$ref: "#/components/schemas/RouteTravelTimes"}
          - {type: "null"}
    RouteTravelTimes:
      type: object
      description: 'One route''s `{from_stop: {to_stop: seconds}}`.'
      additionalProperties: {$ref: "#/components/schemas/ScoreTravelTimeRow"}
    ScoreTravelTimeRow:
      type: object
      description: "`{to_stop: seconds}`; `null` seconds only in a route that is not scored."
      additionalProperties: {type: [number, "null"]}
    InvalidSequenceScores:
      type: object
      description: '{route_id: score}: what an invalid proposal of the route scores.'
      additionalProperties: {type: [number, "null"]}
    ScoreResponse:
      type: object
      required: [mean, routes]
      properties:
        mean:
          type: [number, "null"]
          description: Unweighted mean over the routes that have a score.
        routes: {$ref: "#/components/schemas/RouteScores"}
    RouteScores:
      type: object
      description: "`{route_id: RouteScore}`"
      additionalProperties: {$ref: "#/components/schemas/RouteScore"}
    RouteScore:
      type: object
      required: [score, valid, reason]
      properties:
        score: {type: [number, "null"]}
        valid: {type: boolean}
        reason: {type: [string, "null"]}
    HistoryResponse:
      type: object
      required: [stored, unchanged, rejected, engine_travel_times, warnings]
      properties:
        stored: {type: integer}
        unchanged: {type: integer}
        engine_travel_times:
          type: integer
          description: >-
            Routes of this request (stored or unchanged) given the road-routing engine's
            travel times because they came without any; 0 on a server without an engine.
        warnings:
          type: array
          description: >-
            Routes stored without the engine's times because it gave none (named), and
            the engine's unreachable pairs and far-snapped stops, each naming its route.
          items: {type: string}
        rejected:
          type: array
          description: >-
            Routes not stored, because training would not read them (the challenge readers' checks, e.g. a driven order that is not a permutation of the stops, a stop without finite coordinates, an unknown route_score) or because a value is impossible: a `date_YYYY_MM_DD` that is not a day of the calendar (`2018-02-30`), a `departure_time_utc` that is not an `hh:mm:ss` time of day (`25:99:00`), or a travel-time map that POST /route would refuse (a missing or NaN entry, a negative time, stops other than the route's). The reason names the field.
          items: {$ref: "#/components/schemas/RejectedRoute"}
    RejectedRoute:
      type: object
      required: [route_id, reason]
      properties:
        route_id: {type: string}
        reason: {type: string}
    HistoryStats:
      type: object
      required: [total_routes, stations]
      properties:
        total_routes: {type: integer}
        stations:
          type: array
          items: {$ref: "#/components/schemas/StationHistoryStats"}
    StationHistoryStats:
      type: object
      required: [station_code, routes, with_travel_times, high, medium, low, first_date, last_date]
      properties:
        station_code: {type: string}
        routes: {type: integer}
        with_travel_times: {type: integer}
        high: {type: integer}
        medium: {type: integer}
        low: {type: integer}
        first_date: {type: [string, "null"]}
        last_date: {type: [string, "null"]}
    StoredTravelTimeSource:
      type: string
      enum: [request, osrm]
      description: >-
        Where a stored route's travel times came from: `request`, its upload's own
        `travel_times`; `osrm`, the road-routing engine's, fetched at upload. A route
        without travel times has `null` (training times it with great-circle distances).
        Routes stored before version 0.6 of this document read `request` when they have
        travel times, else `null`.
    RouteLabel:
      type: string
      enum: [High, Medium, Low]
      description: The route's `route_score` in the challenge's data.
    HistorySummary:
      type: object
      required: [route_id, station_code, date, label, stop_count, has_travel_times, travel_time_source]
      properties:
        route_id: {type: string}
        station_code: {type: string}
        date: {type: [string, "null"], format: date}
        label:
          oneOf:
            - {$ref: "#/components/schemas/RouteLabel"}
            - {type: "null"}
        stop_count: {type: integer, description: The route's nodes, the station included.}
        has_travel_times: {type: boolean}
        travel_time_source:
          oneOf:
            - {$ref: "#/components/schemas/StoredTravelTimeSource"}
            - {type: "null"}
    HistoryPage:
      type: object
      required: [routes, next_cursor]
      properties:
        routes:
          type: array
          items: {$ref: "#/components/schemas/HistorySummary"}
        next_cursor:
          type: [string, "null"]
          description: The `cursor` of the next page; `null` on the last one.
    HistoryRoute:
      type: object
      required: [route_id, station_code, date, departure_time, label, stop_count, has_travel_times, travel_time_source, request, actual_sequence]
      properties:
        route_id: {type: string}
        station_code: {type: string}
        date: {type: [string, "null"], format: date}
        departure_time: {type: [string, "null"], description: "`hh:mm:ss` UTC, as stored."}
        label:
          oneOf:
            - {$ref: "#/components/schemas/RouteLabel"}
            - {type: "null"}
        stop_count: {type: integer}
        has_travel_times: {type: boolean}
        travel_time_source:
          oneOf:
            - {$ref: "#/components/schemas/StoredTravelTimeSource"}
            - {type: "null"}
        request: {$ref: "#/components/schemas/RouteRequest"}
        actual_sequence:
          type: array
          description: The node ids in driven order, the station first.
          items: {type: string}
    ModelList:
      type: object
      required: [active_version, serving_version, models]
      properties:
        active_version: {type: [integer, "null"]}
        serving_version: {type: [integer, "null"]}
        models:
          type: array
          description: Newest first.
          items: {$ref: "#/components/schemas/Model"}
    Model:
      type: object
      description: A stored model's summary (its metadata and metrics, not its artifact).
      required: [version, created_at, format_version, job_id, active, serving, metadata, metrics]
      properties:
        version: {type: integer}
        created_at: {type: string, format: date-time}
        format_version: {type: integer}
        job_id: {type: [string, "null"]}
        active: {type: boolean, description: The database's active model.}
        serving: {type: boolean, description: The model this process routes with.}
        metadata:
          oneOf:
            - {$ref: "#/components/schemas/ModelMetadata"}
            - {type: "null"}
        metrics:
          oneOf:
            - {$ref: "#/components/schemas/TrainingMetrics"}
            - {type: "null"}
    ModelMetadata:
      type: object
      additionalProperties: true
      description: >-
        What the model was trained on and with (free-form; written by the trainer): for a
        model trained by the service, `training` (routes, dates, labels), `weights` (per
        station), `options` (the training options) and `params` (the model parameters that
        routing uses again, among them `straight_line_share`).
    TrainingMetrics:
      type: object
      additionalProperties: true
      description: >-
        How a training went (free-form): for a model trained by a job, `training_routes`,
        `holdout_routes`, `holdout_score`, `active_model_holdout_score`, `activated`, and
        `kept_stations` (the stations carried over unchanged from the model that was active
        when the job ended: see `TrainRequest.keep_other_stations`).
    TrainRequest:
      type: object
      additionalProperties: false
      description: Every field is optional; `to_date` is not before `from_date`.
      properties:
        stations:
          type: [array, "null"]
          minItems: 1
          items: {type: string}
          description: Station codes to train on; all stored stations when absent.
        keep_other_stations:
          type: [boolean, "null"]
          default: true
          description: >-
            Whether the job's model also holds, unchanged, the stations of the model that is
            active when the job ends and that this job did not train: training some stations
            then leaves the others as they were (their counts, references and weights) instead
            of dropping them to the unseen-station fallback. The holdout scores (and so
            `if_better`) cover the trained stations only; the pooled fallback weights are
            recomputed over all the model's stations. `false`: the model holds exactly the
            stations trained. A job fails, saying so, when the active model cannot be read.
        from_date: {type: [string, "null"], format: date}
        to_date: {type: [string, "null"], format: date}
        params:
          oneOf:
            - {$ref: "#/components/schemas/TrainParams"}
            - {type: "null"}
        holdout_fraction:
          type: [number, "null"]
          minimum: 0
          exclusiveMaximum: 0.9
          default: 0.2
          description: >-
            Per station, the chronologically last fraction of its routes (by date, departure
            time, route id) is held out of training and scores the new model and the active
            one (for `if_better`): the split `routelore train --split chronological:F` makes
            with F = 1 - holdout_fraction. Every station keeps at least one training route.
            A station's holdout, like its model, depends on its own routes only.
        activate:
          default: if_better
          oneOf:
            - {$ref: "#/components/schemas/ActivatePolicy"}
            - {type: "null"}
        seed:
          type: [integer, "null"]
          minimum: 0
          maximum: 18446744073709551615
          description: >-
            The training seed (else `params.seed`, else 0). Each station draws from its own
            stream, derived from this seed and the station's code (64-bit FNV-1a of the code,
            through SplitMix64), so the same routes, parameters and seed give the same
            station model as `routelore train --seed`, whichever other stations are trained.
        straight_line_share:
          type: [number, "null"]
          minimum: 0
          maximum: 1
          default: 0.5
          description: >-
            The straight line's share in stage 2's travel term (`routelore train
            --straight-line-share`): each stop pair costs (1 - s) times its driving time over
            the route's mean plus s times its great-circle distance over the mean. 0 plans
            the stops on driving times alone (the paper's stage 2). The model keeps it
            (`metadata.params.straight_line_share`) and routes with it; it is fixed when the
            job is planned, so all of a job's stations train with one share.
        alpha:
          type: [number, "null"]
          minimum: 0
          maximum: 1000000
          default: 0.1
          description: >-
            The transition pseudo-count where validation does not choose one (`routelore
            train --alpha`): with `params.validation: null`, or an empty
            `params.validation.alphas`. Validation otherwise chooses it per station among
            `params.validation.alphas` and stores the choice with the station. The model
            keeps it as `metadata.params.zone_model.alpha`.
        backoff:
          default: hierarchy
          description: >-
            How unseen zone transitions are estimated (`--backoff`): `hierarchy` backs off
            through the zone-id ancestors (`A-12.3B`, `A-12.3`, `A-12`, `A`), `none` is
            the paper's pseudo-count alone. `metadata.params.zone_model.backoff`.
          oneOf:
            - {$ref: "#/components/schemas/Backoff"}
            - {type: "null"}
        label_weights:
          description: >-
            Each label's weight in the zone transition counts (`--label-weights`): a route
            labelled `High`, `Medium` or `Low` (`route_score`), or unlabelled, counts this
            many times; 0 leaves that label's routes out of the counts (they still train the
            weights). A label left out weighs 1. `metadata.params.zone_model.labels`.
          oneOf:
            - {$ref: "#/components/schemas/LabelWeights"}
            - {type: "null"}
        reference_routes:
          type: [integer, "null"]
          minimum: 0
          maximum: 1000
          default: 5
          description: >-
            How many of the station's most similar driven routes (zone-set overlap) stage
            1's reference features average (`--reference-routes`); 0 turns the reference
            features off. `metadata.params.reference_routes`.
        reference_weighting:
          default: confidence
          description: >-
            How the reference features mix those routes (`--reference-weighting`):
            `confidence`, each by its share of their overlap times the largest overlap (a
            route with no close past route gets weak reference features), or `share`, the
            share alone. `metadata.params.reference_weighting`.
          oneOf:
            - {$ref: "#/components/schemas/ReferenceWeighting"}
            - {type: "null"}
    Backoff:
      type: string
      enum: [hierarchy, none]
    ReferenceWeighting:
      type: string
      enum: [confidence, share]
    LabelWeights:
      type: object
      additionalProperties: false
      description: A label left out, or `null`, weighs 1.
      properties:
        high: {type: [number, "null"], minimum: 0, maximum: 1000000, default: 1}
        medium: {type: [number, "null"], minimum: 0, maximum: 1000000, default: 1}
        low: {type: [number, "null"], minimum: 0, maximum: 1000000, default: 1}
        unlabeled: {type: [number, "null"], minimum: 0, maximum: 1000000, default: 1}
    ActivatePolicy:
      type: string
      enum: [if_better, always, never]
      description: >-
        Whether the job's model becomes the active one: `if_better` when there is no
        active model or the new model's holdout score is lower (better) than the active
        one's (a scored model also replaces an active one without a holdout score);
        `always`; `never`.
    TrainParams:
      type: object
      additionalProperties: false
      description: >-
        The learning core's training options (`routelore train` has the same); a field left
        out keeps its default. These are the core's own settings, where `null` is only
        allowed as shown (`validation: null` turns validation off).
      properties:
        stage1_epochs: {type: integer, minimum: 0, maximum: 100, default: 1}
        stage2_epochs: {type: integer, minimum: 0, maximum: 100, default: 1}
        stage1_rate: {type: number, minimum: 0, default: 0.001}
        stage2_rate: {type: number, minimum: 0, default: 0.001}
        initial: {$ref: "#/components/schemas/InitialWeights"}
        seed: {type: integer, minimum: 0, maximum: 18446744073709551615, default: 0}
        shuffle: {type: boolean, default: true}
        averaged: {type: boolean, default: false}
        leave_one_out: {type: boolean, default: true}
        warm_start: {type: boolean, default: true}
        budget: {$ref: "#/components/schemas/TspBudget"}
        stage1_features:
          type: array
          description: >-
            Which of the eight stage-1 features beyond the paper are learned (the order of
            `initial.stage1_extra`); an unlearned one keeps its initial weight.
          items: {type: boolean}
          minItems: 8
          maxItems: 8
        validation:
          description: "`null`: no validation."
          oneOf:
            - {$ref: "#/components/schemas/ValidationSettings"}
            - {type: "null"}
        time_windows:
          allOf: [{$ref: "#/components/schemas/TimeWindowPolicy"}]
          default: soft
          description: >-
            How the perceptron's predicted tours keep the windows of history routes that
            have them (a departure time and stops with windows): as routing does under
            the same policy, so both stages' weights are learned under the constraints
            the router applies. `ignore` trains as if no route had windows. Routes
            without windows train the same under every policy.
        lateness_weight:
          type: number
          exclusiveMinimum: 0
          maximum: 1000000
          default: 1
          description: >-
            Under `time_windows: soft`, how many seconds of travel a second of lateness
            costs in the predicted tours.
    InitialWeights:
      type: object
      description: Starting weights of both stages.
      required: [stage1, stage2]
      properties:
        stage1: {type: array, items: {type: number}, minItems: 2, maxItems: 2}
        stage2: {type: array, items: {type: number}, minItems: 7, maxItems: 7}
        stage1_extra:
          type: array
          items: {type: number}
          maxItems: 8
          description: >-
            Stage-1 weights beyond the paper's two, in this order: parent_p, same_parent,
            neighbour_id, same_super, adjacent_super, reference_next, reference_before,
            block_step (a shorter list leaves the later ones 0). Default: all 0, and stage 1's two 0 too
            (the perceptron starts from zero, so its zone orders do not depend on the rate).
    TspBudget:
      type: object
      description: Each TSP call's budget (default 500 iterations, no time limit).
      properties:
        iterations: {type: [integer, "null"], minimum: 0, maximum: 100000}
        millis: {type: [integer, "null"], minimum: 0, maximum: 60000}
    ValidationSettings:
      type: object
      description: >-
        Both stages' settings chosen per station on the chronologically last part of its
        training routes; `null` for none. Stage 1 tries every alpha x rate x epochs x averaged;
        stage 2 every starting row x rate (rate 0 keeps the row), and keeps the first
        row unless another setting is significantly better on validation.
      properties:
        fraction: {type: number, minimum: 0, maximum: 1}
        all_counts: {type: boolean}
        rates: {type: array, items: {type: number, minimum: 0}, maxItems: 8}
        epochs:
          type: array
          description: Stage 1's candidate epoch counts (default [3, 10]).
          items: {type: integer, minimum: 0, maximum: 100}
          maxItems: 4
        averaged: {type: array, items: {type: boolean}, maxItems: 2}
        stage2_starts:
          type: array
          maxItems: 8
          items: {type: array, items: {type: number}, minItems: 7, maxItems: 7}
        stage2_rates: {type: array, items: {type: number, minimum: 0}, maxItems: 8}
        alphas:
          type: array
          description: >-
            Stage 1's candidate transition pseudo-counts, each tried with every rate x
            epochs x averaged (default [0.1, 1, 10]); the chosen one is stored with the
            station and used when routing. Empty: the model parameters' alpha only.
          items: {type: number, minimum: 0, maximum: 1000000}
          maxItems: 4
        lateness_weights:
          type: array
          description: >-
            The lateness weights tried with `soft` windows on the validation routes
            that have windows and travel times (default [1, 0.1, 0.01]), each with both
            ways stage 1 keeps zone windows (searching the zone tour against them, or
            ordering the zones without them and moving only the late zones). Among the
            pairs whose plans keep at least as many of these routes' windows as the
            drivers did (else the pairs keeping the most), the station keeps the one
            whose plans are closest to its drivers' (lowest mean stop score, ties keep
            the earlier) and routes with it unless a request sets
            `options.lateness_weight` (docs/time-windows.md, "Zone detours"). Empty, or
            no windowed validation route: routing weighs lateness at 1 and searches.
          items: {type: number, exclusiveMinimum: 0, maximum: 1000000}
          maxItems: 4
    JobStatus:
      type: string
      enum: [queued, running, succeeded, failed, cancelled]
    Job:
      type: object
      required: [job_id, status, progress, stations, metrics, model_version, error, cancel_requested, attempts, request, created_at, started_at, finished_at]
      properties:
        job_id: {type: string}
        status: {$ref: "#/components/schemas/JobStatus"}
        progress: {$ref: "#/components/schemas/JobProgress"}
        stations:
          type: array
          description: >-
            One entry per station task, in code order (empty until the job is planned). A
            task is claimed by one replica with a lease, like a job; a replica killed
            mid-task loses that task's progress only, and another replica runs it again
            once the lease runs out. Cancelling the job stops every task.
          items: {$ref: "#/components/schemas/StationTask"}
        metrics:
          oneOf:
            - {$ref: "#/components/schemas/TrainingMetrics"}
            - {type: "null"}
        model_version: {type: [integer, "null"]}
        error: {type: [string, "null"]}
        cancel_requested: {type: boolean}
        attempts:
          type: integer
          description: >-
            How many times a replica has started the job's planning or, when more, its
            most interrupted station's task, less the starts a graceful shutdown ended. Work
            whose replica dies (so its lease runs out) is started again by any replica, or
            fails the job when that happens on its third attempt; a replica shutting down
            gracefully puts its work back in the queue and gives the attempt back, so
            rolling restarts never fail a job.
        request:
          description: >-
            The request as the job runs it: checked once when it was posted, every training
            parameter resolved (defaults filled in, `seed` the one used).
          $ref: "#/components/schemas/TrainRequest"
        created_at: {type: string, format: date-time}
        started_at: {type: [string, "null"], format: date-time}
        finished_at: {type: [string, "null"], format: date-time}
    JobProgress:
      type: object
      description: >-
        The job's totals over its stations. A job is first planned (its history read,
        one task per station), then its stations train as tasks on any replica's
        training threads, each scoring its own holdout. Live on the replica running a
        part, otherwise as it last wrote it (every new phase at once, within a phase at
        most a second old). Phases in order: queued, loading history, reading routes,
        training (several stations at once, or none started yet), `training <station>:
        <stage>` while one station trains, evaluating holdout (every station trained),
        done. `done` of `total` sums training's TSP calls over the stations, then
        (evaluating holdout) the holdout routes scored per model; phases that count
        nothing keep the last count. `done` never exceeds `total`; it decreases only
        when a station's task starts over (its replica died); `total` may grow during
        training.
      required: [phase, epoch, done, total, eta_s]
      properties:
        phase: {type: string}
        epoch: {type: [integer, "null"]}
        done: {type: integer, minimum: 0}
        total: {type: integer, minimum: 0}
        eta_s:
          type: [number, "null"]
          minimum: 0
          description: Seconds until `done` reaches `total` at the rate observed so far; null until at least 3% of the count and 3 s have been observed.
    StationTask:
      type: object
      additionalProperties: false
      required: [code, status, phase, done, total, attempts, replica]
      properties:
        code: {type: string}
        status: {$ref: "#/components/schemas/JobStatus"}
        phase: {type: string, description: "`queued`, `loading history`, `training <station>: <stage>`, `evaluating holdout`, `done`."}
        done: {type: integer, minimum: 0, description: Training's TSP calls made.}
        total: {type: integer, minimum: 0, description: Training's TSP calls planned.}
        attempts: {type: integer, minimum: 0}
        replica:
          type: [string, "null"]
          description: The id (`--replica-id`) of the replica running the task, or that ran it last.
    JobAccepted:
      type: object
      required: [job_id, status]
      properties:
        job_id: {type: string}
        status: {$ref: "#/components/schemas/JobStatus"}

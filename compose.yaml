# Two omnisim instances sharing one PostgreSQL store and job queue (issue 18 item 4).
# An example, not run in CI: `docker compose up --build`, then http://localhost:8081 and
# http://localhost:8082 are the same service (put any load balancer in front). Change the
# password and the token before using it anywhere but a laptop.
services:
  postgres:
    image: postgres:15
    environment:
      POSTGRES_USER: omnisim
      POSTGRES_PASSWORD: change-me
      POSTGRES_DB: omnisim
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "omnisim", "-d", "omnisim"]
      interval: 2s
      timeout: 3s
      retries: 30

  # Applies the migrations once (each instance would too, under an advisory lock).
  migrate:
    build: .
    command: ["migrate"]
    environment:
      OMNISIM_DB: postgres://omnisim:change-me@postgres:5432/omnisim
    depends_on:
      postgres:
        condition: service_healthy

  omnisim-a: &instance
    build: .
    environment: &env
      OMNISIM_DB: postgres://omnisim:change-me@postgres:5432/omnisim
      OMNISIM_ADDR: 0.0.0.0:8080
      # The Dockerfile's image listens on 0.0.0.0 and so needs tokens (or
      # OMNISIM_INSECURE_NO_AUTH=true on a trusted network).
      OMNISIM_TOKENS: lab:write:change-this-secret
      OMNISIM_ALLOWED_HOSTS: "*"
      OMNISIM_LEASE_S: "30"
      OMNISIM_MAX_ATTEMPTS: "3"
    ports:
      - "8081:8080"
    depends_on:
      migrate:
        condition: service_completed_successfully

  omnisim-b:
    <<: *instance
    environment: *env
    ports:
      - "8082:8080"

volumes:
  pgdata:

// A queued sensitivity or what-if job of the design page (app/api/routes/sensitivity.py):
// POST the request, then poll the job's URL until it has ended.
import { getJSON, postJSON } from "../api.js";

export const POLL_MS = 500;
const MAX_DROPPED_POLLS = 10; // consecutive polls without an answer before giving up

const wait = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

// POST ``body`` to ``url`` and follow the job it queues: ``onState(job)`` with the 202 answer
// and with every poll's answer ({status: queued|running|done|failed, progress, queued_before}).
// Resolves with the job's document when done; rejects with the ApiError of a refused
// request or an Error with the failed job's reasons.
export async function runJob(url, body, onState) {
  const created = await postJSON(url, body);
  onState({ status: created.status, progress: "queued", queued_before: null });
  let dropped = 0;
  for (;;) {
    await wait(POLL_MS);
    let job;
    try {
      job = await getJSON(created.url);
      dropped = 0;
    } catch (e) {
      // a poll lost on the way (server restarting, network hiccup): the job goes on; ask again
      if (e.transient && ++dropped < MAX_DROPPED_POLLS) continue;
      throw e;
    }
    onState(job);
    if (job.status === "done") return job.result;
    if (job.status === "failed") throw new Error(`the job failed: ${(job.errors || ["no reason given"]).join("; ")}`);
  }
}

// "queued (2 jobs ahead) · 1.5 s" or "running · 3.0 s": where a job is, for a status line.
export function jobStateText(job, seconds) {
  const elapsed = `${seconds.toFixed(1)} s`;
  if (job.status === "queued") {
    const ahead = job.queued_before ? ` (${job.queued_before} job${job.queued_before === 1 ? "" : "s"} ahead)` : "";
    return `queued for a worker${ahead} · ${elapsed}`;
  }
  return `running on a worker · ${elapsed}`;
}

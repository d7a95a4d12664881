// The API token of the viewer (docs/viewer.md, "Access"). With auth on (`mountopt serve
// --auth`) every /api and /viewer request needs `Authorization: Bearer <token>`. This classic
// script, loaded first on every page, keeps the token in the tab's sessionStorage (it is gone
// when the tab closes), adds it to the page's own requests by wrapping fetch (so every page
// and module gets it without passing it around), opens protected links (reports, exports)
// through fetch as well, and shows a bar to enter the token when the server answers 401.
(function () {
  "use strict";
  const KEY = "mountopt.token";
  const PROTECTED = /^\/(api|viewer)\//;
  const plainFetch = window.fetch.bind(window);

  const token = () => sessionStorage.getItem(KEY);
  function protectedUrl(url) {
    const u = new URL(url, window.location.href);
    return u.origin === window.location.origin && PROTECTED.test(u.pathname);
  }

  window.fetch = async function (input, init) {
    const url = typeof input === "string" || input instanceof URL ? String(input) : input.url;
    const t = token();
    if (t && protectedUrl(url)) {
      init = Object.assign({}, init);
      const headers = new Headers(init.headers || (input instanceof Request ? input.headers : undefined));
      headers.set("Authorization", `Bearer ${t}`);
      init.headers = headers;
    }
    const response = await plainFetch(input, init);
    if (response.status === 401 && protectedUrl(url)) {
      showBar(t ? "The server refused this API token." : "This server requires an API token.");
    }
    return response;
  };

  // A link cannot carry a header: with a token set, fetch the file and hand over its blob.
  document.addEventListener("click", async (ev) => {
    const a = ev.target instanceof Element ? ev.target.closest("a[href]") : null;
    if (!a || !token() || !protectedUrl(a.href)) return;
    ev.preventDefault();
    const response = await window.fetch(a.href);
    if (!response.ok) return;
    const blobUrl = URL.createObjectURL(await response.blob());
    if (a.hasAttribute("download")) {
      const name = a.getAttribute("download") || a.pathname.split("/").pop();
      const link = Object.assign(document.createElement("a"), { href: blobUrl, download: name });
      document.body.appendChild(link);
      link.click();
      link.remove();
    } else {
      window.open(blobUrl, a.target || "_self", a.target === "_blank" ? "noopener" : "");
    }
    setTimeout(() => URL.revokeObjectURL(blobUrl), 60_000);
  }, true);

  function showBar(reason) {
    if (document.getElementById("token-bar")) {
      document.getElementById("token-reason").textContent = reason;
      return;
    }
    const bar = document.createElement("form");
    bar.id = "token-bar";
    bar.className = "token-bar";
    bar.innerHTML = '<span id="token-reason" role="alert"></span> ' +
      '<label>API token <input id="token-input" type="password" autocomplete="off" required></label> ' +
      '<button type="submit">Use this token</button> ' +
      '<button type="button" id="token-forget">Forget the token</button>';
    bar.querySelector("#token-reason").textContent = reason;
    bar.querySelector("#token-forget").hidden = !token();
    bar.addEventListener("submit", (ev) => {
      ev.preventDefault();
      sessionStorage.setItem(KEY, bar.querySelector("#token-input").value.trim());
      window.location.reload();
    });
    bar.querySelector("#token-forget").addEventListener("click", () => {
      sessionStorage.removeItem(KEY);
      window.location.reload();
    });
    const place = () => document.body.prepend(bar);
    if (document.body) place(); else document.addEventListener("DOMContentLoaded", place);
  }
})();

// Decodes every event of an LCM log with the classes of a types jar, the way lcm-spy finds its
// decoders (by the 8-byte fingerprint that starts each message). Exits 1 if any event has no
// class or fails to decode: then lcm-spy could not show that channel either.
//
// java -cp lcm.jar:autopilot_msgs.jar:. DecodeLog autopilot_msgs.jar LOG

import java.io.DataInputStream;
import java.io.ByteArrayInputStream;
import java.util.Enumeration;
import java.util.HashMap;
import java.util.Map;
import java.util.TreeMap;
import java.util.zip.ZipEntry;
import java.util.zip.ZipFile;
import lcm.logging.Log;

public class DecodeLog {
  public static void main(String[] args) throws Exception {
    Map<Long, Class<?>> byFingerprint = new HashMap<>();
    try (ZipFile jar = new ZipFile(args[0])) {
      for (Enumeration<? extends ZipEntry> e = jar.entries(); e.hasMoreElements();) {
        String name = e.nextElement().getName();
        if (!name.endsWith(".class")) continue;
        Class<?> c = Class.forName(name.replace('/', '.').replace(".class", ""));
        try {
          byFingerprint.put(c.getField("LCM_FINGERPRINT").getLong(null), c);
        } catch (NoSuchFieldException ignored) {
          // not an LCM type
        }
      }
    }
    Log log = new Log(args[1], "r");
    Map<String, String> typeOf = new TreeMap<>();
    Map<String, Integer> count = new TreeMap<>();
    int bad = 0;
    while (true) {
      Log.Event ev;
      try {
        ev = log.readNext();
      } catch (java.io.EOFException end) {
        break;
      }
      long fp = new DataInputStream(new ByteArrayInputStream(ev.data)).readLong();
      Class<?> c = byFingerprint.get(fp);
      if (c == null) {
        System.out.println("NO CLASS for " + ev.channel);
        bad++;
        continue;
      }
      try {
        c.getConstructor(byte[].class).newInstance((Object) ev.data);
      } catch (Exception ex) {
        System.out.println("DECODE FAILED on " + ev.channel + ": " + ex.getCause());
        bad++;
        continue;
      }
      typeOf.put(ev.channel, c.getName());
      count.merge(ev.channel, 1, Integer::sum);
    }
    for (String ch : count.keySet()) System.out.println(ch + " " + typeOf.get(ch) + " " + count.get(ch));
    System.exit(bad == 0 ? 0 : 1);
  }
}
